"""Point management along Γ1 (``numerics.redistribute``, ``numerics.chord_band``).

``POINTS`` is the registry of ``numerics.redistribute``: ``"none"`` (the paper's: the
points move by (27) only), ``"arclength"`` and ``"curvature"`` (re-place the points
along the run's boundary representation every step, see ``ngslimb.curve.placement``).
``numerics.chord_band = [lo, hi]`` adds refinement and coarsening to any of them:
when a chord leaves [lo h0, hi h0] (h0 the initial mean chord), M = L/h0 points are
placed anew (by arc length for "none"). ``numerics.chord_turning = f`` (> 1) follows the
bends instead: while the usual points would turn a chord's tangent by more than f times
the largest turning of a chord of Γ1(0) (a notch closing to a slit, a tip sharpening),
they are placed by curvature, as many as keep every chord's turning near Γ1(0)'s, and
back to the usual spacing at Γ1(0)'s M once the bend has relaxed
(``redistribute.TurningPoints``). :func:`point_manager` builds the
callable a run uses after each step.
"""

from __future__ import annotations

from typing import Callable

from ..errors import ParameterError
from ..registry import Registry
from .boundary import Boundary
from .placement import TurningPoints, manage_points, redistribute

__all__ = ["PointMode", "POINTS", "point_manager", "check_band", "check_turning"]


class PointMode:
    """One way of moving the points along Γ1 (a registry entry).

    Attributes
    ----------
    name : str
        Its value of ``numerics.redistribute``.
    every_step : bool
        Whether the points are re-placed after every step.
    spacing : str
        The spacing of re-placed points (a mode of ``redistribute.redistribute``).
    """

    name = ""
    every_step = True
    spacing = "arclength"

    def __init__(self, name: str, every_step: bool, spacing: str):
        self.name, self.every_step, self.spacing = name, every_step, spacing

    def __repr__(self) -> str:
        return f"<points {self.name}>"


#: Point management by name (``numerics.redistribute``).
POINTS = Registry("numerics.redistribute", [
    PointMode("none", False, "arclength"),
    PointMode("arclength", True, "arclength"),
    PointMode("curvature", True, "curvature"),
])


def check_band(band) -> tuple[float, float] | None:
    """``numerics.chord_band``: [] (off) or [lo, hi] with 0 < lo < 1 < hi."""
    if not band:
        return None
    if not (len(band) == 2 and 0 < band[0] < 1 < band[1]):
        raise ParameterError(f"numerics.chord_band must be [] or [lo, hi] with 0 < lo < 1 < hi, got {list(band)!r}")
    return float(band[0]), float(band[1])


def check_turning(factor) -> float:
    """``numerics.chord_turning``: 0 (off) or a factor f > 1."""
    ok = isinstance(factor, (int, float)) and not isinstance(factor, bool) and (factor == 0 or 1 < factor < 1e3)
    if not ok:
        raise ParameterError(f"numerics.chord_turning must be 0 (off) or a factor > 1, got {factor!r}")
    return float(factor)


def point_manager(mode: PointMode, band, curve: str, b_initial: Boundary, turning: float = 0.0) -> Callable | None:
    """``manage(b) -> (b, changed)`` after each step, or None when the points move by (27) only.

    Parameters
    ----------
    mode : PointMode
    band : [] or [lo, hi]
    curve : str
        The run's boundary representation: the new points lie on it.
    b_initial : Boundary
        Γ1(0); its mean chord is the target spacing h0, its largest turning per chord
        the target of `turning`.
    turning : float
        0, or the factor f of ``numerics.chord_turning``.

    Raises
    ------
    ParameterError
        A bad band or factor, or both a band and a factor (each would choose M, and
        the band would undo what the bends asked for).
    """
    band = check_band(band)
    turning = check_turning(turning)
    if band is not None and turning:
        raise ParameterError("numerics.chord_band and numerics.chord_turning both choose M: set one of them")
    if not mode.every_step and band is None and not turning:
        return None

    if turning:
        return TurningPoints(b_initial, turning, mode=mode.spacing, curve=curve, every_step=mode.every_step)
    h0 = b_initial.length / b_initial.M

    def manage(b: Boundary):
        if band is not None:
            return manage_points(b, h0, band=band, mode=mode.spacing, curve=curve, every_step=mode.every_step)
        return redistribute(b, mode=mode.spacing, curve=curve), True

    return manage
