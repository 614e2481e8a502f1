"""What a scene that says nothing about its numerics gets: ``numerics.preset``.

A preset answers one question, the tolerance of a scene whose ``numerics.tol_rel`` is
``"auto"`` (the default) and whose ``numerics.tol`` is 0:

- ``"default"``: a scene that leaves its method to ngslimb (every key of
  :data:`METHOD_KEYS` at its default, and no ``[fields]``) is run to
  :data:`DEFAULT_TOL_REL` of the bud's size (``numerics.tol_rel``,
  :mod:`ngslimb.accuracy.tol`): ngslimb chooses M, the element and the steps, and the
  result carries its error estimate. A scene that sets its method is run as it is
  written: the method is the user's, and so are its M and Δt.
- ``"paper"``: the paper's method (SPEC §3: MINI on the polygon, κ of the spline at
  the nodes, Euler at the scene's Δt, a new mesh every step) for every key the scene
  leaves at its default, at the scene's M, and no tolerance. The paper's own scenes
  (``semicircle``, ``three-bumps``) pin it, so that they keep giving the paper's runs
  whatever the default becomes.

A scene with fields keeps its method under ``"default"``: the step control and the
companions see the boundary alone, not the splitting of the fields' transport from the
flow (measured, ``docs/results/default_numerics.md``: ``aer-outgrowth`` and
``condensation`` at ``tol_rel`` = 1e−3 end above the tolerance after four runs, at 6 and 12
times the cost of their own numerics).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..registry import Registry

__all__ = ["Preset", "PRESETS", "AUTO", "DEFAULT_TOL_REL", "PILOT_M_MIN", "METHOD_KEYS", "sets_method"]

#: ``numerics.tol_rel``'s default: the preset's tolerance (the scene layer's ``schema.AUTO``, the same word).
AUTO = "auto"

#: The relative accuracy of the default (``numerics.tol_rel = "auto"`` under ``preset = "default"``).
DEFAULT_TOL_REL = 1e-3

#: The fewest points of a preset's pilot (three-bumps at M = 24 is 1.2e-2 from its M/2, M/4 companions).
PILOT_M_MIN = 24

#: The keys that choose the method; a scene that sets any of them chooses its own.
METHOD_KEYS = ("element", "order", "integrator", "curved", "curvature", "kappa_at", "surface_tension", "redistribute",
               "motion", "chord_band", "chord_turning", "mesh_size", "remesh")


def sets_method(scene) -> str | None:
    """The first key by which `scene` chooses its own method (``numerics.KEY``, or ``[fields]``), or None."""
    for key in METHOD_KEYS:
        if not scene.is_default(f"numerics.{key}"):
            return f"numerics.{key}"
    return "[fields]" if scene.fields else None


@dataclass(frozen=True)
class Preset:
    """One value of ``numerics.preset``: the tolerance ``tol_rel = "auto"`` stands for.

    Attributes
    ----------
    name : str
    tol_rel : float
        The relative tolerance of a scene that leaves its method to ngslimb (0: none).
    summary : str
        One line for ``ngslimb keys``.
    pilot_fraction : float
        The accurate family's pilot, under this preset's own tolerance, at this fraction of the
        scene's M (at least :data:`PILOT_M_MIN`; ``numerics.tol`` given by the scene: its M).
    """

    name: str
    tol_rel: float
    summary: str
    pilot_fraction: float = 1.0

    def tolerance_rel(self, scene) -> float:
        """``numerics.tol_rel`` of `scene` where it is ``"auto"``: this preset's, unless the scene sets its method."""
        return 0.0 if self.tol_rel <= 0 or sets_method(scene) else self.tol_rel


PRESETS = Registry("numerics.preset", [
    # The pilot at M/2: a scene's M is chosen for the paper's second-order method, and the accurate family is
    # third order (the traced outline examples/my_bud.toml, M = 64: at M = 32 estimated 4.3e-4 of its
    # tolerance 1.6e-3 in 5.4 s with the companions; at M = 64, rk23 at 1e-3 sits at its stability limit,
    # estimated 4.7e-3, and the search took 26 s).
    Preset("default", DEFAULT_TOL_REL, f"the method chosen for tol_rel = {DEFAULT_TOL_REL:g}, with its estimate, "
           "where the scene sets no method key and no fields; else the scene's method as written",
           pilot_fraction=0.5),
    Preset("paper", 0.0, "the paper's method (MINI, polygon, Euler at numerics.dt, a mesh per step) for every "
           "method key left at its default; no tolerance"),
])
