"""Starting curves Γ1(0) for the built-in scenes (SPEC §4.1, §4.2).

Each function returns a validated :class:`~ngslimb.boundary.Boundary`. ``SHAPES`` maps
the names used in scenes (``[shape] kind = ...``) to these functions.
"""

from __future__ import annotations

import numpy as np

from .boundary import Boundary
from .errors import ParameterError

__all__ = ["semicircle", "three_bumps", "SHAPES"]


def _check_M(M, minimum=3) -> int:
    if isinstance(M, bool) or not isinstance(M, (int, np.integer)) or M < minimum:
        raise ParameterError(f"shape.M must be an integer >= {minimum}, got {M!r}")
    return int(M)


def _check_positive(name: str, value) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise ParameterError(f"{name} must be positive and finite, got {value!r}")
    return value


def semicircle(M: int = 32, R0: float = 1.0) -> Boundary:
    """The half circle of radius `R0`, M equal-angle chords (SPEC §4.1).

    A_i = R0 (cos θ_i, sin θ_i), θ_i = −π/2 + iπ/M.

    Parameters
    ----------
    M : int
        Number of chords (≥ 3).
    R0 : float
        Radius, > 0.
    """
    M = _check_M(M)
    R0 = _check_positive("shape.R0", R0)
    theta = -np.pi / 2 + np.pi * np.arange(M + 1) / M
    P = R0 * np.c_[np.cos(theta), np.sin(theta)]
    P[[0, -1], 0] = 0.0
    return Boundary(P)


# The documented reading of the paper's non-convex bud (SPEC §4.2): chord counts of
# the five pieces for M = 48, and the arcs as (centre y, radius, +1 outward / −1 inward).
_BUMP_COUNTS = (10, 16, 6, 6, 10)
_READINGS = {
    "out-in-out": ((-0.4, 0.6, +1), (0.4, 0.2, -1), (0.8, 0.2, +1)),
    # Three outward bumps: inward cusps where they meet; folds over after ~1430 steps.
    "out-out-out": ((-0.4, 0.6, +1), (0.4, 0.2, +1), (0.8, 0.2, +1)),
}


def _split_counts(M: int) -> list[int]:
    """Chords per piece for M chords: the paper's 10/16/6/6/10 scaled, largest remainder."""
    w = np.array(_BUMP_COUNTS, dtype=float) * M / sum(_BUMP_COUNTS)
    n = np.maximum(np.floor(w).astype(int), 1)
    while n.sum() < M:
        n[np.argmax(w - n)] += 1
    while n.sum() > M:
        n[np.argmax(n - w)] -= 1
    return n.tolist()


def three_bumps(M: int = 48, reading: str = "out-in-out") -> Boundary:
    """The paper's non-convex bud, in the reading documented in SPEC §4.2.

    Flat bottom (0, −1)→(1, −1), three semicircles with their diameters on x = 1
    (radius 0.6 centred (1, −0.4) outwards, radius 0.2 centred (1, 0.4) inwards,
    radius 0.2 centred (1, 0.8) outwards), flat top (1, 1)→(0, 1). Area 2 + 0.18π.

    Parameters
    ----------
    M : int
        Number of chords; 48 gives the paper's points exactly (10 + 16 + 6 + 6 + 10
        chords, equal on each piece). Other M scale these counts.
    reading : {"out-in-out", "out-out-out"}
        Which way the arcs bulge. "out-in-out" (default) is the only tangent-continuous
        reading; "out-out-out" has inward cusps and is kept for comparison.
    """
    M = _check_M(M, minimum=5)
    if reading not in _READINGS:
        raise ParameterError(f"shape.reading must be one of {sorted(_READINGS)}, got {reading!r}")
    nb, *narcs, nt = _split_counts(M)
    pieces = [np.c_[np.linspace(0.0, 1.0, nb + 1), -np.ones(nb + 1)]]
    for (yc, r, side), n in zip(_READINGS[reading], narcs):
        # From the bottom of the diameter (angle −π/2) to its top, through angle 0
        # (outwards, x = 1 + r) or through angle −π (inwards, x = 1 − r).
        theta = -np.pi / 2 + side * np.pi * np.arange(n + 1) / n
        pieces.append(np.c_[1.0 + r * np.cos(theta), yc + r * np.sin(theta)])
    pieces.append(np.c_[np.linspace(1.0, 0.0, nt + 1), np.ones(nt + 1)])
    P = np.vstack([pieces[0]] + [p[1:] for p in pieces[1:]])
    return Boundary(P)


SHAPES = {"semicircle": semicircle, "three-bumps": three_bumps}
