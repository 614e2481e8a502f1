"""The interior mesh size (``numerics.mesh_size``, ngslimb.mesh.mesh_size): uniform, or graded by a recovery
estimate."""

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.mesh.domain import triangles
from ngslimb.mesh.mesh_size import MESH_SIZES, recovery_indicators


def _fit(h, e):
    return float(np.polyfit(np.log(h), np.log(e), 1)[0])


@pytest.mark.parametrize("order", [1, 2])
def test_the_recovery_indicators_converge_with_the_gradient_error(order):
    """Σ η_T² of a smooth field's interpolant falls as h^(2k), as ‖∇(v − v_h)‖² does, and is within 3x of it."""
    import ngsolve as ng
    from netgen.geom2d import unit_square

    x, y = ng.x, ng.y
    v = ng.CF((ng.sin(3 * x) * ng.cos(2 * y), ng.exp(x * y)))
    grad = ng.CF((3 * ng.cos(3 * x) * ng.cos(2 * y), -2 * ng.sin(3 * x) * ng.sin(2 * y), y * ng.exp(x * y),
                  x * ng.exp(x * y)), dims=(2, 2))
    hs, est, true = [0.1, 0.05, 0.025], [], []
    for h in hs:
        mesh = ng.Mesh(unit_square.GenerateMesh(maxh=h))
        vh = ng.GridFunction(ng.VectorH1(mesh, order=order))
        vh.Set(v)
        eta = recovery_indicators(vh, mesh, order)
        assert eta.shape == (mesh.ne,)
        est.append(float(np.sqrt(np.sum(eta**2))))
        E = ng.Grad(vh) - grad
        true.append(float(np.sqrt(ng.Integrate(ng.InnerProduct(E, E), mesh))))
    assert abs(_fit(hs, true) - order) <= 0.2
    assert abs(_fit(hs, est) - order) <= 0.2
    assert all(1 / 3 <= e / t <= 3 for e, t in zip(est, true, strict=True)), (est, true)


def _bumps(**values):
    sc = nl.scenes.load("three-bumps")
    return sc.with_values({"shape.M": 24, "numerics.n_axis": 8, "numerics.t_end": 0.004, "numerics.dt": 1e-3,
                           **values})


def test_a_graded_mesh_is_finer_where_the_bud_bends():
    """Three-bumps: the mesh after a solve, graded by its estimate, has more triangles than the uniform one,
    its smallest near Γ1's notch, where it splits chords; the uniform mesh splits none."""
    import ngsolve as ng

    # The first mesh has no solve before it (uniform); the second, of the same boundary, is graded by its solve.
    first, graded = _graded_after_one_solve(_bumps(**{"numerics.mesh_size": "estimate",
                                                      "numerics.element": "taylor-hood"}))
    assert len(first.inserted) == 0 and len(graded.inserted) > 0
    assert graded.mesh.ne > first.mesh.ne
    area = np.asarray(ng.Integrate(ng.CF(1.0), graded.mesh, element_wise=True).NumPy())
    X = graded.vertex_coordinates()
    tri = triangles(graded.mesh.ngmesh)
    small = X[tri].mean(axis=1)[area <= np.quantile(area, 0.05)]
    # Three-bumps' notch (at M = 24 the points (0.827, 0.3) and (0.827, 0.5)); the axis is x = 0.
    assert np.all(np.hypot(small[:, 0] - 0.83, small[:, 1] - 0.4) < 0.35), small


def test_a_linear_velocity_asks_for_no_grading():
    """The semicircle's velocity is linear (v = S x / 2): its gradient is recovered exactly, and the meshes
    of a graded run are the uniform ones (the same end points to round-off)."""
    sc = nl.scenes.load("semicircle").with_values({"shape.M": 16, "numerics.n_axis": 10, "numerics.t_end": 0.05,
                                                   "numerics.dt": 0.01})
    a = nl.simulate(sc)
    b = nl.simulate(sc.with_values({"numerics.mesh_size": "estimate"}))
    assert b.status == "finished"
    assert np.array_equal(a.diagnostics["triangles"], b.diagnostics["triangles"])
    assert np.abs(a.final_boundary - b.final_boundary).max() < 1e-12


def test_mesh_size_names_are_checked():
    assert list(MESH_SIZES) == ["uniform", "estimate"]
    with pytest.raises(ParameterError, match="numerics.mesh_size .*did you mean 'estimate'"):
        nl.scenes.load("semicircle").with_values({"numerics.mesh_size": "estimat"}).compose()


@pytest.mark.slow
def test_a_graded_mesh_is_closer_to_a_fine_reference_than_the_uniform_one():
    """Three-bumps to T = 0.05 (curved P2, quintic κ at quadrature points, arclength points, one mesh per step,
    rk23): at M = 48 the graded meshes are more than 5x closer to a fine uniform reference (M = 192,
    n_axis = 40) than the uniform ones, at the same points."""
    from ngslimb.accuracy.tol import FAMILY
    from ngslimb.verify.distance import hausdorff

    sc = nl.scenes.load("three-bumps").replace(t_end=0.05).with_values(
        {**FAMILY, "numerics.chord_turning": 0.0, "numerics.rtol": 1e-5, "numerics.atol": 1e-7})
    ref = nl.simulate(sc.with_values({"shape.M": 192, "numerics.n_axis": 40, "numerics.mesh_size": "uniform",
                                      "numerics.rtol": 1e-6, "numerics.atol": 1e-8}))
    err = {}
    for ms in ("uniform", "estimate"):
        res = nl.simulate(sc.with_values({"shape.M": 48, "numerics.n_axis": 20, "numerics.mesh_size": ms}))
        assert res.status == "finished", res.message
        err[ms] = hausdorff(res.final_boundary, ref.final_boundary)
    assert err["estimate"] < err["uniform"] / 5, err


def _graded_after_one_solve(sc):
    from ngslimb.stepping.rhs import RightHandSide

    rhs = RightHandSide(sc.make_physics(), sc.compose())
    b = sc.make_boundary()
    first = rhs.solve(0.0, b).domain
    rhs.keep_only(b)
    return first, rhs.solve(0.0, nl.Boundary(b.points.copy())).domain


def test_a_split_mesh_is_graded_at_netgens_sizes():
    """Scott–Vogelius meshes are Alfeld splits (3 triangles of each of Netgen's): graded from the split mesh,
    the next mesh has about 3x the triangles of the Taylor–Hood one, not ever more."""
    counts = {}
    for el in ("taylor-hood", "scott-vogelius"):
        first, graded = _graded_after_one_solve(_bumps(**{"numerics.mesh_size": "estimate", "numerics.element": el}))
        counts[el] = (first.mesh.ne, graded.mesh.ne)
    assert counts["scott-vogelius"][0] == 3 * counts["taylor-hood"][0]
    assert 2.5 <= counts["scott-vogelius"][1] / counts["taylor-hood"][1] <= 3.5, counts
