"""A scene run in three dimensions (``shape.symmetry = "none"``): its keys checked, the skin made, the run.

The scene's outline is the meridian section of the starting body (symmetric about the
axis, M even, ``ngslimb.model.symmetry.Solid``); :func:`skin_of` turns it into the
triangulated skin Γ1 (``ngslimb.curve.surface.revolve``) and :func:`simulate_surface`
grows it with ``ngslimb.simulation.surface_run``. The keys a 3D run reads:

- ``physics.mu``, ``physics.S``, ``physics.gamma``: numbers or formulas in x, y, z, t;
- ``numerics.element`` ("mini", "taylor-hood" of order 2), ``numerics.skin``,
  ``numerics.surface_tension``, ``numerics.integrator`` ("euler", "rk4"),
  ``numerics.dt``, ``numerics.t_end``, ``numerics.maxh`` (the tetrahedra's size; "auto":
  1.5 × the skin's mean edge), ``numerics.wave_check`` (a growing grid-scale wave of the
  skin stops the run), ``numerics.curved`` (the skin's edges bent through its vertex normals,
  ``ngslimb.mesh.volume.curve_skin``: what Taylor–Hood P2 needs);
- ``output.save_every``.

A key the 3D run has no counterpart for, set away from its default, is refused up front
with the reason (:func:`check`); ``numerics.tol_rel = "auto"`` means no tolerance here.
"""

from __future__ import annotations

import time

from ..curve.surface import revolve
from ..errors import ParameterError
from ..model.physics3d import Physics3D
from .surface_run import SurfaceRun, run_surface

__all__ = ["check", "skin_of", "physics_of", "simulate_surface", "INTEGRATORS_3D"]

#: The integrators a 3D run takes, by their scene names (``surface_run.SURFACE_INTEGRATORS``).
INTEGRATORS_3D = {"euler": "euler", "rk4": "rk4"}

# Keys with no 3D counterpart: the values a 3D run accepts, and why the others cannot be.
_ONLY = {
    "numerics.kappa_at": (("nodes",), "the surface tension comes from the skin's own geometry (Bänsch's form)"),
    "numerics.redistribute": (("none",), "the skin's vertices are relaxed tangentially after every step instead"),
    "numerics.motion": (("nodal",), "the vertices move with (v·ν)ν"),
    "numerics.remesh": (("every-step",), "a new volume mesh is made for every stage"),
    "numerics.mesh_size": (("uniform",), "the volume mesh is uniform"),
    "numerics.inverse": (("umfpack",), "the 3D systems are solved by UMFPACK"),
    "numerics.estimate": (("none",), "there are no companion runs in 3D"),
    "numerics.chord_band": (([],), "the skin keeps its vertices"),
    "numerics.chord_turning": ((0.0,), "the skin keeps its vertices"),
    "physics.body_wall": (("slip",), "the wall is the slip plane x = 0"),
    "physics.base_rate": ((0.0,), "the wall is the slip plane x = 0"),
    "physics.f": (([0.0, 0.0],), "a body force in 3D has three components, which the scene has no key for"),
}


def check(scene) -> None:
    """ParameterError naming the first key of `scene` that a 3D run cannot take, and why."""
    for key, (allowed, why) in _ONLY.items():
        section, _, name = key.partition(".")
        value = getattr(scene, section)[name]
        if value not in allowed:
            raise ParameterError(f"{key} = {value!r} is not available for a bud in three dimensions "
                                 f"(shape.symmetry = \"none\"): {why}")
    n = scene.numerics
    if n["integrator"] not in INTEGRATORS_3D:
        raise ParameterError(f"numerics.integrator = {n['integrator']!r}: a bud in three dimensions steps with "
                             f"{' or '.join(INTEGRATORS_3D)} (fixed steps)")
    if n["element"] not in ("mini", "taylor-hood") or (n["element"] == "taylor-hood" and n["order"] not in (0, 2)):
        raise ParameterError(f"numerics.element = {n['element']!r} (order {n['order']}): a bud in three dimensions "
                             "takes mini or taylor-hood of order 2")
    if n["tol"] > 0 or (n["tol_rel"] != "auto" and n["tol_rel"] > 0):
        raise ParameterError("numerics.tol and numerics.tol_rel choose M and the steps from companion runs, which a "
                             "bud in three dimensions does not have: set dt and M")
    if scene.fields:
        raise ParameterError("[fields] are not available for a bud in three dimensions")
    if scene.output["observed"]:
        raise ParameterError("output.observed compares outlines: not available for a bud in three dimensions")


def skin_of(scene):
    """Γ1(0) of `scene` as a triangulated surface: its outline turned about the axis."""
    return revolve(scene.make_boundary().points)


def physics_of(scene) -> Physics3D:
    """The :class:`~ngslimb.model.physics3d.Physics3D` of the scene's physics section."""
    p = scene.physics
    return Physics3D(mu=p["mu"], S=p["S"], gamma=p["gamma"])


def simulate_surface(scene) -> SurfaceRun:
    """Run `scene` in three dimensions (checked by :func:`check` first); the run carries its scene."""
    check(scene)
    n = scene.numerics
    t0 = time.perf_counter()
    res = run_surface(skin_of(scene), physics_of(scene), dt=n["dt"], t_end=n["t_end"],
                      integrator=INTEGRATORS_3D[n["integrator"]], element=n["element"], skin=n["skin"],
                      surface_tension=n["surface_tension"], save_every=max(1, scene.output["save_every"]),
                      maxh=None if n["maxh"] == "auto" else n["maxh"], wave_check=bool(n["wave_check"]),
                      curved=bool(n["curved"]))
    res.scene = scene
    res.wall_time = time.perf_counter() - t0
    return res
