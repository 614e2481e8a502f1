"""Starting curves Γ1(0): the built-in scenes (SPEC §4.1, §4.2) and user outlines.

Each function returns a validated :class:`~ngslimb.curve.boundary.Boundary`. ``SHAPES`` maps
the names used in scenes (``[shape] kind = ...``) to these functions; shapes built
through it are checked by :func:`right_angle_warnings` (``Scene.warnings``): Γ1 should
meet the axis at a right angle.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np

from ..errors import BoundaryError, ParameterError
from .boundary import Boundary

__all__ = ["semicircle", "perturbed_semicircle", "three_bumps", "half_ellipse", "points", "align_to_axis",
           "move_rigidly", "alignment_report", "read_points", "resolve_file", "right_angle_defect",
           "right_angle_warnings", "SHAPES"]

log = logging.getLogger(__name__)

# Deviation (degrees) of an end chord from the horizontal above which we warn: the
# clamped spline forces a right angle there, so a larger one bends Γ1 visibly.
_RIGHT_ANGLE_TOL_DEG = 10.0
# Ends within this fraction of the outline's length from x = 0 are put on the axis:
# a traced outline rarely hits x = 0 to the last digit.
_SNAP_REL_TOL = 1e-6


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


def perturbed_semicircle(M: int = 64, R0: float = 1.0, amplitude: float = 0.02, mode: int = 8,
                         profile: str = "cosine") -> Boundary:
    """A semicircle with a radial wave: r(θ) = R0 (1 + ε cos(k (θ + π/2))), M equal-angle chords.

    The wave has dr/dθ = 0 at both ends for every integer k, so Γ1 still meets the
    axis at a right angle (13). Surface tension smooths the wave out; a time step
    beyond the capillary limit makes it (or the grid-scale modes) grow instead,
    which is what the stability study measures. With ``profile = "legendre"`` the wave
    is r(θ) = R0 (1 + ε P_k(cos θ)), the shape mode k of a sphere (θ from the x axis;
    an even k meets the wall at a right angle), for a bud of revolution
    (``ngslimb.verify.revolution.sphere_mode_rate``).

    Parameters
    ----------
    M : int
        Number of chords (≥ 3).
    R0 : float
        Mean radius, > 0.
    amplitude : float
        Relative amplitude ε, 0 ≤ ε < 1.
    mode : int
        Number k of half-waves along Γ1 (the degree of P_k), ≥ 0.
    profile : str
        "cosine" (default) or "legendre".
    """
    M = _check_M(M)
    R0 = _check_positive("shape.R0", R0)
    eps = float(amplitude)
    if not (0 <= eps < 1):
        raise ParameterError(f"shape.amplitude must be in [0, 1), got {amplitude!r}")
    if isinstance(mode, bool) or not isinstance(mode, (int, np.integer)) or mode < 0:
        raise ParameterError(f"shape.mode must be an integer >= 0, got {mode!r}")
    if profile not in ("cosine", "legendre"):
        raise ParameterError(f"shape.profile must be \"cosine\" or \"legendre\", got {profile!r}")
    theta = -np.pi / 2 + np.pi * np.arange(M + 1) / M
    if profile == "cosine":
        wave = np.cos(mode * (theta + np.pi / 2))
    else:
        wave = np.polynomial.legendre.Legendre.basis(mode)(np.cos(theta))
    r = R0 * (1 + eps * wave)
    P = r[:, None] * np.c_[np.cos(theta), np.sin(theta)]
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
    for (yc, r, side), n in zip(_READINGS[reading], narcs, strict=True):
        # From the bottom of the diameter (angle −π/2) to its top, through angle 0
        # (outwards, x = 1 + r) or through angle −π (inwards, x = 1 − r).
        theta = -np.pi / 2 + side * np.pi * np.arange(n + 1) / n
        pieces.append(np.c_[1.0 + r * np.cos(theta), yc + r * np.sin(theta)])
    pieces.append(np.c_[np.linspace(1.0, 0.0, nt + 1), np.ones(nt + 1)])
    P = np.vstack([pieces[0]] + [p[1:] for p in pieces[1:]])
    return Boundary(P)


def half_ellipse(M: int = 32, a: float = 1.0, b: float = 1.0) -> Boundary:
    """Half an ellipse, M equal-angle chords: A_i = (a cos θ_i, b sin θ_i), θ_i = −π/2 + iπ/M.

    Parameters
    ----------
    M : int
        Number of chords (≥ 3).
    a : float
        Semi-axis along x (how far the bud reaches out), > 0.
    b : float
        Semi-axis along y, > 0: Γ2 has length 2b. ``a == b`` gives `semicircle`.
    """
    M = _check_M(M)
    a = _check_positive("shape.a", a)
    b = _check_positive("shape.b", b)
    theta = -np.pi / 2 + np.pi * np.arange(M + 1) / M
    P = np.c_[a * np.cos(theta), b * np.sin(theta)]
    P[[0, -1], 0] = 0.0
    return Boundary(P)


def points(file: str = "", M: int = 0, resample: bool = False, base_dir: str = "", align: bool = False) -> Boundary:
    """Γ1 from a file of outline points (``[shape] kind = "points"``).

    Parameters
    ----------
    file : str
        A text file (two columns x, y separated by commas or whitespace; ``#``
        starts a comment; the first line may be a header) or a ``.npz`` file (key
        ``points`` of shape (n, 2), or keys ``x`` and ``y`` of shape (n,)), or a
        ``.npy`` array of shape (n, 2). At least 4 points.
    M : int
        Number of chords after resampling; 0 keeps the points as given.
    resample : bool
        Put M + 1 points equally spaced in arc length along the polygon through
        the given points (both ends kept). Needs M ≥ 3.
    base_dir : str
        Folder a relative `file` is taken from (the scene file's); "" is the
        current directory.
    align : bool
        Move the outline rigidly so that its base chord (first point to last) lies on
        the axis x = 0 with the bud on x > 0 (:func:`align_to_axis`): a traced outline
        whose ends sit off the body wall. ``Scene.notes`` reports the angle and how far
        each end moved.

    Returns
    -------
    Boundary
        The points counter-clockwise from the bottom end: an outline given from
        the top end is reversed. Ends within 1e-6 of the outline's length from
        x = 0 are put on the axis.

    Raises
    ------
    ParameterError
        Missing, unreadable or malformed file, wrong array shape, fewer than 4
        points, or M and resample inconsistent. The message names the file.
    BoundaryError
        The points are not a valid Γ1 (an end off the axis, a self-crossing, ...);
        the message names the file.

    Notes
    -----
    An outline that does not meet the axis at a right angle is accepted;
    :func:`right_angle_warnings` (``Scene.warnings``) says so.
    """
    if not isinstance(file, (str, Path)) or not str(file):
        raise ParameterError('shape.file is required for shape.kind = "points" (a CSV or NPZ file of x, y points)')
    if isinstance(M, bool) or not isinstance(M, (int, np.integer)) or M < 0:
        raise ParameterError(f"shape.M must be an integer >= 0, got {M!r}")
    path = resolve_file(file, base_dir)
    if M > 0 and not resample:
        raise ParameterError(
            f"{path}: shape.M = {M} is only used when resampling; set shape.resample = true "
            "(or M = 0 to keep the points as given)"
        )
    if resample and M < 3:
        raise ParameterError(f"{path}: shape.resample = true needs shape.M >= 3 chords, got M = {M}")
    P = read_points(path)
    if len(P) < 4:
        raise ParameterError(f"{path}: needs at least 4 points (M >= 3), got {len(P)}")
    if align:
        P = align_to_axis(P)[0]
    P = _orient_and_snap(P, path)
    if resample:
        P = _resample(P, int(M))
    try:
        boundary = Boundary(P)
    except BoundaryError as err:
        hint = "" if align or "off the axis" not in str(err) else " (shape.align = true puts the base chord on it)"
        raise BoundaryError(f"{path}: {err}{hint}") from None
    return boundary


def move_rigidly(P, motion) -> np.ndarray:
    """The outline P moved by ``motion = (dx, dy, angle)``: turned counter-clockwise by angle (radians)
    about the middle of its base chord (its first and last point), then shifted by (dx, dy)."""
    P = np.asarray(P, dtype=float)
    dx, dy, a = motion
    mid = 0.5 * (P[0] + P[-1])
    c, s = np.cos(a), np.sin(a)
    return (P - mid) @ np.array([[c, s], [-s, c]]) + (mid + np.array([dx, dy]))


def align_to_axis(P) -> tuple[np.ndarray, dict]:
    """The outline moved rigidly so that its base chord lies on the axis x = 0, the bud on x > 0.

    The base chord joins the first and the last point (the bud's ends on the body wall).
    It is turned about its midpoint to the vertical and moved along x onto the axis, the
    midpoint keeping its height, so that an outline traced nearly in the axis' frame
    moves little.

    Parameters
    ----------
    P : array_like, shape (n, 2)
        The traced points, either end first.

    Returns
    -------
    Q : ndarray, shape (n, 2)
        The moved points, in the given order, both ends on x = 0.
    report : dict
        ``angle_deg`` (the rotation, counter-clockwise), ``moved`` (how far the first and
        the last point moved) and ``base`` (the base chord's length).

    Raises
    ------
    ParameterError
        For ends that coincide (no base chord to align).
    """
    P = np.asarray(P, dtype=float)
    mid, d = 0.5 * (P[0] + P[-1]), P[-1] - P[0]
    base = float(np.hypot(*d))
    if not base > 0:
        raise ParameterError("shape.align: the outline's two ends coincide: there is no base chord to put on the axis")
    angle = 0.5 * np.pi - np.arctan2(d[1], d[0])  # the chord turned to point along +y
    for turn in (angle, angle + np.pi):  # the bud on x > 0: one of the two turns that make the chord vertical
        Q = move_rigidly(P, (-mid[0], 0.0, turn))  # about the base's middle, then onto the axis
        if np.mean(Q[:, 0]) > 0:
            break
    Q[[0, -1], 0] = 0.0
    deg = float(np.degrees(np.angle(np.exp(1j * turn))))
    return Q, {"angle_deg": deg, "moved": [float(np.hypot(*(Q[k] - P[k]))) for k in (0, -1)], "base": base}


def alignment_report(file: str, base_dir: str = "") -> dict:
    """:func:`align_to_axis`'s report for the outline in `file` (what ``shape.align`` did to it)."""
    return align_to_axis(read_points(resolve_file(file, base_dir)))[1]


def right_angle_defect(boundary) -> float:
    """How far Γ1 is from meeting the axis at a right angle (SPEC (13)), in degrees.

    Parameters
    ----------
    boundary : Boundary or array_like, shape (M + 1, 2)
        The points A0 … AM.

    Returns
    -------
    float
        The larger, over the two ends, of the angle between the horizontal and Γ1's
        end tangent (see `_end_deviations`), in [0, 90]. 0 for a curve leaving the
        axis horizontally.
    """
    return max(_end_deviations(boundary))


# -- helpers ----------------------------------------------------------------------------
def _end_deviations(boundary) -> tuple[float, float]:
    """Angles (degrees) from the horizontal of Γ1's tangent at its bottom and top ends.

    Two estimates of the end tangent, the end chord itself and its second-order
    extrapolation from the two end chords; the smaller deviation counts. The chord
    alone flags a coarsely sampled curve that does meet the axis at a right angle (a
    semicircle at M = 8: first chord 11° off, extrapolation 0°); the extrapolation
    alone flags a flat first chord followed by a corner. Both large: a real defect.
    """
    P = np.asarray(getattr(boundary, "points", boundary), dtype=float)

    def off_horizontal(theta):
        d = abs(np.degrees(np.angle(np.exp(1j * theta))))  # wrapped to [0, 180]
        return min(d, 180 - d)

    out = []
    for A0, A1, A2 in ((P[0], P[1], P[2]), (P[-1], P[-2], P[-3])):
        th1 = np.arctan2(A1[1] - A0[1], A1[0] - A0[0])
        th2 = np.arctan2(A2[1] - A1[1], A2[0] - A1[0])
        turn = np.angle(np.exp(1j * (th2 - th1)))
        out.append(float(min(off_horizontal(th1), off_horizontal(th1 - 0.5 * turn))))
    return tuple(out)


def right_angle_warnings(boundary: Boundary) -> list[str]:
    """A line for each end of `boundary` whose tangent is far from horizontal (none if both are fine).

    Γ1 must meet the axis at a right angle (it follows from v·τ = 0 and v1 = 0 there);
    the boundary representations enforce it, so an outline that does not is bent
    over its last chords.
    """
    return [f"Γ1 meets the axis at {90 - dev:.0f}° at its {end} end, not at a right angle; the boundary "
            "representation bends it there to leave the axis horizontally"
            for end, dev in zip(("bottom", "top"), _end_deviations(boundary), strict=True)
            if dev > _RIGHT_ANGLE_TOL_DEG]


def resolve_file(file, base_dir) -> Path:
    """`file` taken from `base_dir` unless absolute; ParameterError if it is not a file."""
    path = Path(file).expanduser()
    if not path.is_absolute():
        path = Path(base_dir or ".") / path
    if not path.is_file():
        raise ParameterError(f"shape.file: no such file {path}")
    return path


def read_points(path: Path) -> np.ndarray:
    """The points in `path`, shape (n, 2), finite; ParameterError naming the file otherwise."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".npz":
            P = _read_npz(path)
        elif suffix == ".npy":
            P = np.load(path, allow_pickle=False)
        else:
            P = _read_text(path)
    except ParameterError:
        raise
    except (OSError, ValueError, UnicodeDecodeError) as err:
        # np.load raises ValueError/OSError for files that are not what their name says.
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ParameterError(f"{path}: cannot read outline points: {reason}") from None
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ParameterError(f"{path}: outline points must have shape (n, 2), got {P.shape}")
    if not np.all(np.isfinite(P)):
        k = int(np.flatnonzero(~np.all(np.isfinite(P), axis=1))[0])
        raise ParameterError(f"{path}: point {k} is not finite: {P[k].tolist()}")
    return P


def _read_npz(path: Path) -> np.ndarray:
    with np.load(path, allow_pickle=False) as data:
        if "points" in data:
            return np.asarray(data["points"], dtype=float)
        if "x" in data and "y" in data:
            x, y = np.asarray(data["x"], dtype=float), np.asarray(data["y"], dtype=float)
            if x.ndim != 1 or x.shape != y.shape:
                raise ParameterError(f"{path}: x and y must be 1-D of equal length, got {x.shape} and {y.shape}")
            return np.c_[x, y]
        raise ParameterError(f'{path}: expected key "points", or keys "x" and "y"; found {sorted(data.files)}')


def _read_text(path: Path) -> np.ndarray:
    rows = []
    first = True
    for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = [f for f in re.split(r"[,\s]+", line) if f]
        try:
            values = [float(f) for f in fields]
        except ValueError:
            if first:  # a header such as "x, y"
                first = False
                continue
            raise ParameterError(f"{path}, line {lineno}: expected two numbers x, y, got {line!r}") from None
        first = False
        if len(values) != 2:
            raise ParameterError(f"{path}, line {lineno}: expected two columns x, y, got {len(values)}: {line!r}")
        rows.append(values)
    return np.array(rows, dtype=float).reshape(-1, 2)


def _orient_and_snap(P: np.ndarray, path: Path) -> np.ndarray:
    """P counter-clockwise (bottom end first) with near-axis ends put on x = 0."""
    P = P.copy()
    if P[-1, 1] < P[0, 1]:
        # Traced from the top end: the same curve walked the other way is the Γ1 we want.
        log.info("%s: outline starts at its top end; reversed to run from the bottom end", path)
        P = P[::-1].copy()
    length = float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())
    tol = _SNAP_REL_TOL * length
    for k in (0, -1):
        # Larger offsets are left for Boundary to report as an end off the axis.
        if abs(P[k, 0]) <= tol:
            P[k, 0] = 0.0
    return P


def _resample(P: np.ndarray, M: int) -> np.ndarray:
    """M + 1 points equally spaced in arc length along the polygon P, shape (n, 2); ends kept."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    target = s[-1] * np.arange(M + 1) / M
    Q = np.c_[np.interp(target, s, P[:, 0]), np.interp(target, s, P[:, 1])]
    Q[0], Q[-1] = P[0], P[-1]
    return Q


SHAPES = {
    "semicircle": semicircle,
    "three-bumps": three_bumps,
    "half-ellipse": half_ellipse,
    "perturbed-semicircle": perturbed_semicircle,
    "points": points,
}
