"""``numerics.inverse = "amg-gmres"`` (ngslimb.fem.inverse.AmgGmres): GMRES with a multigrid, against UMFPACK."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")
from ngslimb import shapes
from ngslimb.errors import ParameterError, SolverError
from ngslimb.fem.inverse import SOLVERS, AmgGmres
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.domain import mesh_domain
from ngslimb.model.physics import Physics

# coarse_size = 40: a multigrid of two or three levels already on these small meshes (the
# default, 400, would factorise their whole velocity block and test nothing of the cycle).
SMALL = dict(coarse_size=40)


def _domain(M):
    return mesh_domain(shapes.perturbed_semicircle(M=M), n_axis=round(20 * M / 32))


def _apart(a, b):
    x, y = a.gfu.vec.FV().NumPy(), b.gfu.vec.FV().NumPy()
    return np.abs(x - y).max() / np.abs(y).max()


@pytest.mark.parametrize("element", ["mini", "taylor-hood"])
@pytest.mark.parametrize("skin", ["paper", "free-surface"])
def test_the_direct_solution_to_1e_8(element, skin):
    # Velocity, pressure and multiplier together (the multiplier, weakly held by the augmented
    # Lagrangian, is the least accurate part: about 1e-10 at rtol = 1e-12).
    ph = Physics(1.0, 2.0, 1.0)
    dom = _domain(24)
    ref = StokesSolver(ph, element=element, skin=skin).solve(dom)
    solver = StokesSolver(ph, element=element, skin=skin, inverse=AmgGmres(**SMALL))
    assert _apart(solver.solve(dom), ref) < 1e-8
    assert solver.iterations > 5


def test_an_attached_growing_base_the_same_as_direct():
    # The lifting of the wall velocity and both components fixed on Γ2.
    ph = Physics(1.0, 2.0, 1.0, body_wall="attached", base_rate=0.5)
    dom = _domain(24)
    ref = StokesSolver(ph).solve(dom)
    assert _apart(StokesSolver(ph, inverse=AmgGmres(**SMALL)).solve(dom), ref) < 1e-8


@pytest.mark.parametrize("element", ["mini", "taylor-hood"])
def test_iterations_do_not_grow_with_the_mesh(element):
    ph = Physics(1.0, 2.0, 1.0)
    counts = []
    for M in (24, 48, 96):  # measured: MINI 41, 45, 45; Taylor–Hood P2 49, 54, 56
        solver = StokesSolver(ph, element=element, inverse=AmgGmres(**SMALL))
        solver.solve(_domain(M))
        counts.append(solver.iterations)
    assert 10 <= min(counts) and max(counts) <= 1.25 * min(counts) + 3, counts


def test_no_convergence_is_a_solver_error():
    solver = StokesSolver(Physics(1.0, 2.0, 1.0), inverse=AmgGmres(maxiter=1, **SMALL))
    with pytest.raises(SolverError, match="did not converge"):
        solver.solve(_domain(16))


def test_split_chords_go_the_direct_way():
    # Tied multipliers: the system through scipy's direct solver, as for "schur-cg".
    ph = Physics(1.0, 2.0, 0.5)
    dom = mesh_domain(shapes.three_bumps(M=48), n_axis=20, maxh=0.07)
    assert len(dom.inserted) > 0
    ref = StokesSolver(ph).solve(dom)
    assert _apart(StokesSolver(ph, inverse="amg-gmres").solve(dom), ref) < 1e-10


def test_registered_and_checks_its_parameters():
    assert isinstance(SOLVERS.lookup("amg-gmres"), AmgGmres)
    for bad in (dict(rtol=0), dict(maxiter=0), dict(modes=3), dict(theta=1.5), dict(restart=2.5), dict(rho=-1)):
        with pytest.raises(ParameterError):
            AmgGmres(**bad)
