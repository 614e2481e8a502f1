"""One state of a run meshed and solved again, for figures and files (a saved boundary has no solution).
"""

from __future__ import annotations

from ..curve.boundary import Boundary
from ..errors import ParameterError
from ..mesh.domain import mesh_domain

__all__ = ["solve_state"]


def solve_state(scene, points, t: float = 0.0):
    """Mesh and solve one state of a run, e.g. a saved boundary, for figures and files.

    Parameters
    ----------
    scene : Scene
        Supplies the physics and numerics (mesh settings, element, representation).
    points : ndarray, shape (M + 1, 2), or Boundary
        The boundary A0…AM.
    t : float
        The time, for data that depend on it.

    Returns
    -------
    StokesSolution
        With ``.domain`` the mesh it was solved on (with ``numerics.mesh_size =
        "estimate"``, graded by the estimate of a first solve on the uniform mesh).

    Raises
    ------
    ParameterError
        If the scene's physics reads fields (``ngslimb.fem.fields``): a saved state has no field values.
    """
    read = scene.physics_info.fields_read
    if read:
        raise ParameterError(f"scene {scene.name}: the physics reads the fields {', '.join(sorted(read))}, which a "
                             "saved state does not hold: the run's own files have its solutions (RunWriter)")
    b = points if isinstance(points, Boundary) else Boundary(points)
    num = scene.compose()
    solver = num.make_solver(scene.make_physics())
    sol = solver.solve(mesh_domain(b, num.mesh), t, dt=num.dt)
    if num.mesh_size.graded:
        # A graded run's mesh comes from the solve before it: this state's own on the uniform mesh, here.
        sizing = num.make_sizing()
        sizing.observe(sol)
        sol = solver.solve(mesh_domain(b, num.mesh, size_field=sizing.field()), t, dt=num.dt)
    return sol
