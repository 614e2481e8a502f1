"""The 3D hybrid Stokes problem (ngslimb.fem.stokes3d) against exact solutions, and against the
axisymmetric solver.

- Uniform growth of the hemisphere: v = (S/3) X, p = 2γ/R, so v·ν = SR/3 on Γ1 with either skin
  (``ngslimb.verify.revolution.hemisphere_exact``). The flow is linear and lies in every velocity
  space: the error is the surface tension's on a polyhedral Γ1 alone (the discrete force is the
  cotangent Laplacian of the vertices, O(h²) in a weak norm, O(1) at the irregular vertices of
  valence 4 of the octahedral refinement). Measured at the vertices in the L²(Γ1) norm (lumped):
  MINI with the free surface h² (fitted 2.11 on levels 4, 6, 8; 2.02 to level 12); with the
  paper's skin h^1.5, the Nitsche penalty (βμ/h)^{1/2} times the O(h²) of the normals in v × ν
  (fitted 1.35 on 4, 6, 8; 1.51 to 12). The largest vertex error is first order for both.
  Taylor–Hood P2 on flat facets is worse (0.08 at level 8, order 1.1–1.25): its edge dofs resolve
  the force concentrated on the facets' edges; it needs a curved Γ1.
- The shape mode l = 2 of a sphere (S = 0) decays at Lamb's rates ``sphere_mode_rate``: 8/21 and
  20/19 γ/(μR). The two solves share one mesh (moved radially by ε P2), so the difference is the
  mode's alone.
"""

import numpy as np
import pytest

from ngslimb.curve.shapes import semicircle
from ngslimb.curve.surface import Surface
from ngslimb.errors import ParameterError
from ngslimb.fem.stokes import StokesSolver
from ngslimb.fem.stokes3d import Stokes3D
from ngslimb.mesh.domain import MeshSettings, mesh_domain
from ngslimb.mesh.volume import mesh_volume
from ngslimb.model.physics import Physics
from ngslimb.model.physics3d import Physics3D
from ngslimb.verify.revolution import hemisphere_exact, sphere_mode_rate


def _order(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


def _growth_errors(skin, element="mini", levels=(4, 6, 8), S=2.0):
    vn_exact = float(hemisphere_exact(0.0, S=S)["vn"])
    h, l2, top = [], [], []
    for n in levels:
        s = Surface.hemisphere(level=n)
        vn = Stokes3D(Physics3D(S=S), element=element, skin=skin).solve(mesh_volume(s)).normal_velocity()
        w = s.vertex_areas
        h.append(s.h)
        l2.append(np.sqrt(np.sum(w * (vn - vn_exact) ** 2) / w.sum()))
        top.append(np.abs(vn - vn_exact).max())
    return np.array(h), np.array(l2), np.array(top)


@pytest.mark.parametrize("skin, expected, finest", [("free-surface", 2.0, 4e-3), ("paper", 1.5, 1.0e-2)])
def test_uniform_growth_normal_velocity_converges(skin, expected, finest):
    h, l2, top = _growth_errors(skin)
    p = _order(h, l2)
    assert abs(p - expected) <= 0.2, (skin, p, l2)
    assert l2[-1] < finest, l2
    q = _order(h, top)  # the irregular vertices: first order
    assert abs(q - 1.0) <= 0.3, (skin, q, top)


def test_taylor_hood_runs_and_is_limited_by_the_flat_facets():
    h, l2, _ = _growth_errors("free-surface", "taylor-hood", levels=(3, 4))
    assert l2[1] < l2[0] < 0.3, l2


P2 = np.polynomial.legendre.Legendre.basis(2)


def _mode_rate(skin, level, eps=1e-3):
    """−(dε/dt)/ε of r = R(1 + ε P2(cos θ)) from two solves on one mesh, R = μ = γ = 1."""
    s = Surface.hemisphere(level=level)
    vm0 = mesh_volume(s)
    X = vm0.coordinates
    r = np.linalg.norm(X, axis=1)
    cos = np.divide(X[:, 0], r, out=np.zeros_like(r), where=r > 0)
    vm1 = vm0.with_vertices(X * (1 + eps * P2(cos))[:, None])
    solver = Stokes3D(Physics3D(S=0.0), skin=skin)
    d = solver.solve(vm1).normal_velocity() - solver.solve(vm0).normal_velocity()
    c = s.vertices[:, 0]
    B = np.c_[np.ones_like(c), P2(c), np.polynomial.legendre.Legendre.basis(4)(c)]
    w = np.sqrt(s.vertex_areas)
    coef = np.linalg.lstsq(B * w[:, None], d * w, rcond=None)[0]  # the even modes of the hemisphere
    return s.h, -coef[1] / eps


@pytest.mark.parametrize("skin, tol", [("paper", 0.25), ("free-surface", 0.1)])
def test_sphere_mode_l2_decays_at_lambs_rate(skin, tol):
    _, rate = _mode_rate(skin, 8)
    exact = sphere_mode_rate(2, skin)
    assert abs(rate - exact) <= tol * exact, (skin, rate, exact)


@pytest.mark.slow
@pytest.mark.parametrize("skin, expected", [("paper", 1.7), ("free-surface", 1.5)])
def test_sphere_mode_rate_converges(skin, expected):
    # Measured: paper 0.0717, 0.0280, 0.0219 (fitted 1.70), free surface 0.0804, 0.0361, 0.0284
    # (1.50) at levels 8, 12, 16: between first and second order, not clean (Netgen's meshes differ
    # from level to level; the rate is a weak quantity of the mode, so h² is the hope).
    hs, errs = [], []
    for n in (8, 12, 16):
        h, rate = _mode_rate(skin, n)
        hs.append(h)
        errs.append(abs(rate - sphere_mode_rate(2, skin)))
    p = _order(hs, errs)
    assert abs(p - expected) <= 0.2, (skin, p, errs)
    assert errs[-1] < 0.04 * sphere_mode_rate(2, skin) + 0.01


S2 = "0.4 + 4*exp(-((x-1)**2 + y**2)/0.15)"
S3 = "0.4 + 4*exp(-((x-1)**2 + y**2 + z**2)/0.15)"


def _axisymmetric(skin, M):
    b = semicircle(M=M)
    sol = StokesSolver(Physics(mu=1, S=S2, gamma=1), symmetry="axisymmetric", skin=skin).solve(
        mesh_domain(b, MeshSettings(symmetry="axisymmetric")))
    vn = sol.normal_velocity()
    return vn[M // 2], vn[M]


def _three_d(skin, level):
    s = Surface.hemisphere(level=level)
    vn = Stokes3D(Physics3D(S=S3), skin=skin).solve(mesh_volume(s)).normal_velocity()
    return vn[np.argmax(s.vertices[:, 0])], vn[s.rim].mean()


@pytest.mark.parametrize("skin", ["paper", "free-surface"])
def test_agrees_with_the_axisymmetric_solver(skin):
    # Measured (tip, rim): paper 2D M = 64 (1.0465, 0.10594), M = 128 (1.0439, 0.10600); 3D level 8
    # (0.978, 0.1059), 12 (1.025, 0.1050), 16 (1.013, 0.1052); free surface 2D (0.7159, 0.14245),
    # (0.7204, 0.14248); 3D (0.621, 0.1406), (0.713, 0.1414), (0.696, 0.1416). The tip is a vertex of
    # valence 4 of the octahedral refinement, its error first order (the uniform growth's): the 3D
    # tip's differences between levels (≈ 0.05 at level 8) are its error bar.
    tip2, rim2 = _axisymmetric(skin, 64)
    tip3, rim3 = _three_d(skin, 8)
    assert abs(tip3 - tip2) <= 0.15 * tip2, (tip3, tip2)
    assert abs(rim3 - rim2) <= 0.02 * rim2, (rim3, rim2)


@pytest.mark.slow
@pytest.mark.parametrize("skin", ["paper", "free-surface"])
def test_agrees_with_the_axisymmetric_solver_finer(skin):
    tip2, rim2 = _axisymmetric(skin, 128)
    tip3, rim3 = _three_d(skin, 16)
    tip_err = abs(_three_d(skin, 12)[0] - tip3)
    assert abs(tip3 - tip2) <= 3 * tip_err + 0.01, (tip3, tip2, tip_err)
    assert abs(rim3 - rim2) <= 0.01 * rim2, (rim3, rim2)


def test_a_nonpositive_viscosity_is_refused():
    with pytest.raises(ParameterError, match="physics.mu must be positive"):
        Physics3D(mu=0.0)
    vm = mesh_volume(Surface.hemisphere(level=3))
    with pytest.raises(ParameterError, match="physics.mu must be positive in Ω"):
        Stokes3D(Physics3D(mu="x - 0.5")).solve(vm)


def test_bad_options_are_refused():
    with pytest.raises(ParameterError):
        Physics3D(f=(0.0, 0.0))
    with pytest.raises(ParameterError, match="physics.S"):
        Physics3D(S="2*w")
    with pytest.raises(ParameterError):
        Stokes3D(Physics3D(), element="p7")
    with pytest.raises(ParameterError):
        Stokes3D(Physics3D(), surface_tension="semi-implicit").solve(mesh_volume(Surface.hemisphere(level=3)))
