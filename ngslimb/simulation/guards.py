"""Checks after every step that end a run before it goes wrong (besides Boundary's own).

Every boundary a run makes is validated by :class:`~ngslimb.curve.boundary.Boundary`
(self-intersection, the ends on the axis, non-finite points), every mesh by
``ngslimb.mesh.domain`` and every solution by ``ngslimb.fem.stokes``. A guard here looks at a
valid state and says when it is about to become invalid; ``guards_for`` lists those
a scene's numerics ask for.
"""

from __future__ import annotations

import math

import numpy as np

from ..curve.boundary import Boundary

__all__ = ["Guard", "PinchOff", "StepCollapse", "GridWave", "Unresolved", "saw_tooth", "guards_for"]


class Guard:
    """A check of each new state: ``check(boundary, stepper=None) -> message or None``.

    `stepper` is the run's integrator after the step (its ``t``, ``last_dt``, ``t_end``,
    ``adaptive``), for the guards that look at the time stepping. An `advisory` guard's
    message does not stop the run: the run notes it (``Result.advice``) and goes on.
    """

    advisory = False

    def check(self, boundary: Boundary, stepper=None) -> str | None:
        raise NotImplementedError

    def fresh(self) -> "Guard":
        """The guard for a new run (a guard that remembers earlier states starts afresh)."""
        return self


class PinchOff(Guard):
    """A cut forming: two non-neighbouring parts of Γ1 ∪ Γ2 closer than `min_gap` chord lengths.

    The state is kept (it is valid, only about to pinch off); the run stops there.
    """

    def __init__(self, min_gap: float):
        self.min_gap = float(min_gap)

    def check(self, boundary: Boundary, stepper=None) -> str | None:
        gap = boundary.narrowest_gap()
        if gap.relative < self.min_gap:
            return (f"a cut is forming (pinch-off): {gap.describe(boundary.M)} "
                    f"(numerics.min_gap = {self.min_gap:g})")
        return None


class StepCollapse(Guard):
    """An adaptive step that has collapsed: at its size the run would need more than
    `max_steps` more steps to reach t_end.

    Where the step control keeps shrinking the step (a cusp forming, a curvature the
    points no longer resolve), a run would otherwise grind on for hours without a
    word. It stops with the step, the time, and where the curvature is largest, the
    state kept. Fixed-step runs are never stopped by it: their step is the user's.
    """

    def __init__(self, curve: str = "spline", max_steps: float = 2e5):
        self.curve = curve
        self.max_steps = float(max_steps)

    def check(self, boundary: Boundary, stepper=None) -> str | None:
        if stepper is None or not getattr(stepper, "adaptive", False) or not stepper.last_dt or stepper.t_end is None:
            return None
        left = (stepper.t_end - stepper.t) / stepper.last_dt
        if left <= self.max_steps:
            return None
        kappa = np.abs(boundary.curve(self.curve).kappa)
        i = int(np.argmax(kappa))
        x, y = boundary.points[i]
        return (f"the adaptive step has collapsed to {stepper.last_dt:.2g} ({left:.2g} more steps to t_end = "
                f"{stepper.t_end:g}); max |κ| = {kappa[i]:.3g} at A_{i} ({x:.4g}, {y:.4g}): a cusp may be forming "
                "there")


def saw_tooth(points) -> tuple[float, int]:
    """Amplitude of the grid-scale (alternating) part of Γ1's turning, and where it is largest.

    e_i = (A_{i+1} − 2A_i + A_{i−1})·ν_i / h_i is the turning of the polygon at A_i
    (about κ_i h_i on a smooth curve), ν_i the unit normal of the chord A_{i−1}A_{i+1}
    and h_i the mean of the two chords. Its alternating part (−1)^i e_i averaged over
    four neighbours cancels a smooth turning and keeps a saw-tooth: the amplitude, in
    radians per chord, and the point at the middle of the largest window.
    """
    P = np.asarray(points, dtype=float)
    if len(P) < 7:
        return 0.0, 0
    d2 = P[2:] - 2 * P[1:-1] + P[:-2]
    t = P[2:] - P[:-2]
    n = np.stack([t[:, 1], -t[:, 0]], axis=1) / np.linalg.norm(t, axis=1)[:, None]
    ch = np.linalg.norm(np.diff(P, axis=0), axis=1)
    h = 0.5 * (ch[1:] + ch[:-1])
    e = np.einsum("ij,ij->i", d2, n) / h
    s = e * (-1.0) ** np.arange(len(e))
    w = np.abs(np.convolve(s, np.full(4, 0.25), mode="valid"))
    k = int(np.argmax(w))
    return float(w[k]), k + 2 + 1  # window k covers e_k…e_{k+3}, i.e. A_{k+1}…A_{k+4}


class GridWave(Guard):
    """A grid-scale wave of Γ1 that grows at every one of the last `window` steps, by
    more than `growth` in all and above `floor` (radians of turning per chord), at a
    steady rate (the second half of the window's log-growth at least `steady` times the
    first's): the step is above the explicit stability limit (SPEC §4.3, Δt ≈ 1.5 μh/γ
    for Euler).

    An unstable explicit run otherwise ends "finished" with a saw-tooth riding on its
    result, or stops only when the boundary crosses itself. The state is kept.
    """

    def __init__(self, window: int = 10, growth: float = 3.0, floor: float = 2e-3, steady: float = 0.6):
        self.window, self.growth, self.floor, self.steady = int(window), float(growth), float(floor), float(steady)
        self._hist: list = []
        self._M = None

    def fresh(self) -> "GridWave":
        return type(self)(self.window, self.growth, self.floor, self.steady)

    def measure(self, boundary) -> tuple[float, str]:
        """The wave's amplitude (radians per chord) and where it is largest."""
        w, i = saw_tooth(boundary.points)
        return w, f"A_{i}"

    what = "Γ1"

    def size(self, boundary) -> int:
        """How many points the state has (another number starts a new history)."""
        return len(boundary.points)

    def check(self, boundary, stepper=None) -> str | None:
        n = self.size(boundary)
        if n != self._M:  # new points (refined, coarsened): a new history
            self._hist, self._M = [], n
        w, where = self.measure(boundary)
        h = self._hist
        h.append(w)
        del h[: max(0, len(h) - self.window - 1)]
        if len(h) <= self.window or not all(b > a for a, b in zip(h, h[1:], strict=False)):
            return None
        if h[-1] < self.growth * h[0] or h[-1] < self.floor:
            return None
        # An instability grows geometrically, at a steady rate; a saw-tooth of the shape itself that appears
        # (growth concentrated at a tip, uneven chords) grows from nothing at a falling rate, like t: its
        # second half-window grows far less than its first (tip-growth: log ratio 0.6 against 1.8).
        mid = len(h) // 2
        if math.log(h[-1] / h[mid]) < self.steady * math.log(h[mid] / h[0]):
            return None
        dt = getattr(stepper, "last_dt", None)
        at = f"Δt = {dt:.3g} is" if dt else "the step is"
        return (f"a grid-scale wave of {self.what} is growing (saw-tooth {h[0]:.2g} → {h[-1]:.2g} rad per chord "
                f"over the last {self.window} steps, largest near {where}): {at} above the explicit stability "
                "limit; take a smaller numerics.dt, an adaptive integrator, or numerics.surface_tension = "
                "\"semi-implicit\"")


class Unresolved(Guard):
    """Advice, once per run: the points no longer resolve the shape the law makes.

    The largest turning of the polygon A0…AM from one chord to the next, against that of the
    first state the guard sees (after the first step): above `factor` times that, and above `floor` radians,
    a chord is off its arc by about hθ/8 more than at the start (a tip that grows stretches
    its chords, a notch that closes crowds them). Measured, paper's numerics: a tip law
    S = 0.2 + 8 exp(−((x−1)² + y²)/0.05) from the half disc at M = 48 turns by 0.33 rad at
    t = 0.4 from 0.065 (0.19 with the points at equal arc length); three-bumps from 0.52 to
    1.42 as its notch closes; tip-growth 0.21 and the traced outline of examples/my_bud.toml
    0.27 stay below. ``numerics.chord_turning`` (points that follow the bends) is its cure,
    and a run with it gets no such advice; where the chords at the sharpest turn are longer
    than the mean chord (a tip, not a notch) the advice names equal arcs (``redistribute =
    "arclength"``) too.
    """

    advisory = True

    def __init__(self, factor: float = 2.0, floor: float = 0.3):
        self.factor, self.floor = float(factor), float(floor)
        self.theta0 = None
        self.said = False

    def fresh(self) -> "Unresolved":
        return Unresolved(self.factor, self.floor)

    def check(self, boundary: Boundary, stepper=None) -> str | None:
        theta = _largest_turning(boundary.points)
        if self.theta0 is None:
            self.theta0 = theta
            return None
        if self.said or theta <= max(self.factor * self.theta0, self.floor):
            return None
        self.said = True
        where = f" at t = {stepper.t:.6g}" if stepper is not None else ""
        # Long chords at the sharpest turn are a tip the law pulls out (equal arcs keep them equal); short
        # ones a notch that crowds them (measured at the advice: a tip law 1.2-2.1 times the mean chord,
        # three-bumps' notch 0.21).
        stretched = _turning_chords(boundary.points) > 1.0
        cure = ("its chords are stretched there: numerics.redistribute = \"arclength\" keeps them equal; "
                if stretched else "")
        return (f"the points no longer resolve Γ1{where}: a chord turns by {theta:.2g} rad, {theta / self.theta0:.2g} "
                f"times as much as at the start ({self.theta0:.2g}: a stretched tip or a crowded notch); "
                f"{cure}numerics.chord_turning = 2 places the points by the bends")


def _turnings(P) -> tuple[np.ndarray, np.ndarray]:
    """The angles (radians) between consecutive chords of the polygon P, and the chords' lengths."""
    d = np.diff(np.asarray(P, dtype=float), axis=0)
    a = np.arctan2(d[:, 1], d[:, 0])
    return np.abs(np.angle(np.exp(1j * np.diff(a)))), np.linalg.norm(d, axis=1)


def _turning_chords(P) -> float:
    """The mean length of the two chords at the sharpest turn of the polygon P, over its mean chord."""
    turn, h = _turnings(P)
    k = int(np.argmax(turn))
    return float(0.5 * (h[k] + h[k + 1]) / h.mean())


def _largest_turning(P) -> float:
    """The largest angle (radians) between consecutive chords of the polygon P."""
    turn, _ = _turnings(P)
    return float(turn.max()) if len(turn) else 0.0


def guards_for(numerics) -> tuple[Guard, ...]:
    """The guards of a scene's numerics section (a mapping of its keys): the pinch-off check
    (``min_gap`` > 0), the collapse of an adaptive step (always), a growing grid-scale wave
    (``wave_check``), and the advice that the points no longer resolve Γ1 (without
    ``chord_turning``, which makes them follow it)."""
    guards = (PinchOff(numerics["min_gap"]),) if numerics["min_gap"] > 0 else ()
    guards += (StepCollapse(numerics["curvature"]),)
    guards += (GridWave(),) if numerics["wave_check"] else ()
    return guards + (() if numerics["chord_turning"] else (Unresolved(),))
