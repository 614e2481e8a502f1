"""The base of the boundary integrators, and forward Euler (27).

The state is the array of points A0…AM. A right-hand side ``rhs(t, boundary)``
returns the point velocities, shape (M + 1, 2); each call is one remesh and one
Stokes solve, so the number of calls (``nsolves``) is the cost of a run. A
right-hand side whose solve depends on the step it is taken for (semi-implicit
surface tension: a linearly implicit Euler step) says so with ``uses_dt = True``
and is called as ``rhs(t, boundary, dt)``. An integrator is a subclass of
:class:`Integrator` that writes only ``_step_impl`` (scipy's ``OdeSolver``); the base class
keeps the time and the counters. Every state an integrator builds, stages included, is made
with :meth:`Boundary.moved`, which validates it and keeps A0 and AM on the axis x = 0.
This module does not import NGSolve.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..curve.boundary import Boundary
from ..errors import ParameterError, StepTooLarge

__all__ = ["Integrator", "ForwardEuler", "RHS", "MIN_STEP_REL", "FIRST_STEPS", "check_first_step",
           "check_positive", "chord_limit"]


RHS = Callable[[float, Boundary], np.ndarray]


# Smallest step an adaptive integrator may take, relative to max(1, |t|): far below
# any physical time scale, far above the spacing of floats near t.
MIN_STEP_REL = 1e-12


#: ``numerics.first_step`` of the adaptive integrators: "given" (numerics.dt is the first try) or "auto"
#: (chosen from the velocities at the start, :meth:`StepControl._choose_first`).
FIRST_STEPS = ("given", "auto")


def check_first_step(value) -> str:
    """``numerics.first_step``, checked: one of :data:`FIRST_STEPS`."""
    if value not in FIRST_STEPS:
        raise ParameterError(f"numerics.first_step must be one of {list(FIRST_STEPS)}, got {value!r}")
    return value


def check_positive(name: str, value, *, allow_inf: bool = False) -> float:
    """`value` as a float if it is a positive (finite) number, else ParameterError naming `name`."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} must be a positive number, got {value!r}")
    value = float(value)
    if math.isnan(value) or value <= 0 or (math.isinf(value) and not allow_inf):
        raise ParameterError(f"{name} must be a positive {'' if allow_inf else 'finite '}number, got {value!r}")
    return value


class Integrator:
    """Base class of boundary integrators (after scipy's ``OdeSolver``).

    Parameters
    ----------
    rhs : callable ``rhs(t, boundary) -> ndarray (M + 1, 2)``
        Velocity of each tracked point; one call is one remesh and one Stokes solve.
    boundary : Boundary
        Γ1 at `t0`.
    t0 : float
        Initial time.
    dt : float
        Step size Δt > 0; for an adaptive integrator, the size of the first try.
    t_end : float, optional
        Time not to step past. A step that reaches it sets ``t = t_end`` exactly;
        without it ``t + (t_end − t)`` may miss `t_end` by one unit in the last place
        (about 2 % of random cases).
    max_chord_change : float, optional
        The largest change of a chord in one explicit move, relative to its length
        (``numerics.max_chord_change``; default the class attribute, 0.5; 0: no
        limit). A move beyond it raises StepTooLarge (`_move`): a fixed step fails
        naming the Δt that would do, an adaptive try is shortened.

    Attributes
    ----------
    t : float
        Current time.
    boundary : Boundary
        Current Γ1. A caller may replace it between steps (e.g. after
        redistributing the points); the integrator then starts afresh from it.
    dt : float
        Fixed step: the step size. Adaptive: the next proposed step size.
    last_dt : float or None
        Size of the last accepted step (None before the first).
    nsteps, nsolves, nrejected : int
        Accepted steps, right-hand-side evaluations (Stokes solves) and rejected
        tries (always 0 for fixed-step integrators).
    order : int
        Order of accuracy (class attribute).
    adaptive : bool
        Whether the integrator chooses its step sizes (class attribute).
    stages : int
        Right-hand-side evaluations per step without rejections (class attribute);
        a first-same-as-last (FSAL) pair counts one less than its tableau.
    error_order : int or None
        Order q of the embedded lower-order solution of an adaptive pair, whose
        local error O(h^(q+1)) the controller equalises (class attribute).
    linearly_implicit : bool
        Whether every evaluation is the start of an Euler step of known size, so a
        right-hand side that is a linearly implicit Euler step (``uses_dt``) keeps
        the scheme's order (class attribute).
    name : str
        Its key in ``INTEGRATORS`` (class attribute).

    Notes
    -----
    :meth:`step` does the bookkeeping and calls ``_step_impl``. Rules for a subclass:

    1. Implement ``_step_impl(self, h) -> (success, message, h_taken)``. A
       fixed-step integrator advances by exactly `h`; an adaptive one by at most
       `h` (it may retry smaller steps) and returns the size it took.
       Pass the size of the Euler step an evaluation starts to :meth:`rhs`.
    2. On success set ``self.boundary`` to the new state; an adaptive integrator
       also sets ``self.dt`` to its next proposal. On failure leave
       ``self.boundary`` as it was and return ``(False, message, 0.0)``.
    3. Do not touch ``self.t``, ``self.last_dt``, ``self.nsteps``: :meth:`step`
       sets them on success. Call the right-hand side through :meth:`rhs`, which
       counts ``nsolves``; count rejected tries in ``self.nrejected``.
    4. Build every stage with :meth:`_move` (``Boundary.moved`` within the chord
       limit): the ends stay on the axis and an invalid stage raises BoundaryError
       (StepTooLarge beyond the limit). A fixed-step integrator lets it propagate
       (the run fails); an adaptive one treats it as a rejection.
    5. Unknown keyword arguments raise (a simulator should not ignore them); the
       keyword options a class takes are listed by :func:`integrator_options`.
    """

    name: str = ""
    order: int = 1
    adaptive: bool = False
    stages: int = 1
    error_order: int | None = None
    linearly_implicit: bool = False
    # The largest change of a chord in one move, relative to its length (`_move`): a
    # step beyond it is not taken (fixed step: the run fails naming the Δt that would
    # do; adaptive: a smaller try). A saw-tooth of amplitude a changes its chords by
    # about 2a/h, so 0.5 lets no point move by more than a quarter of its chords
    # against its neighbours, where a fold starts at about half. Explicit steps only
    # (a right-hand side that does not use dt).
    max_chord_change: float = 0.5
    # C of the explicit stability limit Δt ≈ C μh/γ of the scheme with explicit surface
    # tension (examples/stability.py: Euler 1.55 at M = 64, 1.43 at M = 32; the others in
    # proportion to their measured ratios to Euler; the M = 32 values, the lower ones).
    # None: no such limit is known or it does not apply.
    explicit_limit: float | None = None

    def __init__(self, rhs: RHS, boundary: Boundary, t0: float = 0.0, dt: float = 1e-3, *,
                 t_end: float | None = None, max_chord_change: float | None = None):
        if max_chord_change is not None:
            self.max_chord_change = chord_limit(max_chord_change)
        if not isinstance(dt, (int, float)) or isinstance(dt, bool) or not np.isfinite(dt) or dt <= 0:
            raise ParameterError(f"numerics.dt must be a positive number, got {dt!r}")
        if t_end is not None and not (np.isfinite(t_end) and t_end >= t0):
            raise ParameterError(f"numerics.t_end must be a finite time >= t0 = {t0!r}, got {t_end!r}")
        self._rhs = rhs
        # A right-hand side that is a (linearly implicit) Euler step needs its size.
        self.rhs_uses_dt = bool(getattr(rhs, "uses_dt", False))
        self.boundary = boundary
        self.t = float(t0)
        self.t_end = None if t_end is None else float(t_end)
        self.dt = float(dt)
        self.last_dt: float | None = None
        self.nsteps = 0
        self.nsolves = 0
        self.nrejected = 0

    def rhs(self, t: float, boundary: Boundary, dt: float | None = None) -> np.ndarray:
        """Evaluate the point velocities (counts one solve).

        `dt` is the size of the step the evaluation is used for; it reaches the
        right-hand side only if that says ``uses_dt``.
        """
        self.nsolves += 1
        if self.rhs_uses_dt:
            return self._rhs(t, boundary, dt)
        return self._rhs(t, boundary)

    def step(self, dt: float | None = None, land_at: float | None = None) -> tuple[bool, str | None]:
        """Advance by one step.

        Parameters
        ----------
        dt : float, optional
            Fixed step: the step size (default ``self.dt``; ``self.dt`` is not
            changed). Adaptive: an upper bound for this step (default no bound
            other than the proposal ``self.dt``), so ``step(min(stepper.dt,
            t_end - stepper.t))`` lands on `t_end`.
        land_at : float, optional
            A time not to step past, landed on exactly as `t_end` is (``output.times``).

        Returns
        -------
        success : bool
        message : str or None
            Why the step failed (None on success). On failure t, boundary and
            nsteps are unchanged.
        """
        h = self._proposal() if dt is None else check_positive("the step size dt", dt)
        landing = False
        stop = self.t_end if land_at is None or (self.t_end is not None and self.t_end < land_at) else land_at
        if stop is not None:
            left = stop - self.t
            if left <= 0:
                return False, f"already at t = {stop:.6g}" + (" (t_end)" if stop == self.t_end else "")
            # A fixed step within round-off of the stop lands on it (the schedule's stretches end there).
            if h >= left or (dt is not None and land_at is not None and h >= left * (1 - 1e-9)):
                h, landing = left, True
        try:
            success, message, h_taken = self._step_impl(h)
        except StepTooLarge as exc:
            # A fixed step (an adaptive one retries smaller in `_controlled`): it fails as an
            # invalid stage does, with the step that would do.
            raise StepTooLarge(f"Δt = {h:.3g} {exc}: the step is not taken; {self._safe_step(h * exc.factor * 0.9)}",
                               exc.factor) from None
        if success:
            self.t = stop if landing and h_taken == h else self.t + h_taken
            self.last_dt = h_taken
            self.nsteps += 1
        return success, message

    def _proposal(self) -> float:
        """The size of the next step when the caller gives none."""
        return self.dt

    def _step_impl(self, h: float) -> tuple[bool, str | None, float]:
        raise NotImplementedError

    def _safe_step(self, chord_safe: float) -> str:
        """What a refused fixed step says: the Δt that keeps the chords within the limit and, for an explicit
        scheme with constant μ and γ, the stability limit ``explicit_limit`` μh/γ of the shortest chord h."""
        what = f"Δt ≤ {chord_safe:.2g} would keep every chord within the limit in this step"
        tau = getattr(self._rhs, "capillary_time", lambda b: None)(self.boundary)
        if self.explicit_limit and tau is not None:
            limit = self.explicit_limit * tau
            what = (f"Δt ≤ {min(chord_safe, limit):.2g} would be safe here: {chord_safe:.2g} keeps every chord "
                    f"within the limit in this step, and the explicit stability limit of {self.name} is about "
                    f"{self.explicit_limit:g} μh/γ = {limit:.2g} (h the shortest chord)")
        return what + "; set numerics.dt, or use an adaptive integrator, which shortens such steps itself"

    def _move(self, boundary: Boundary, displacement: np.ndarray) -> Boundary:
        """``boundary.moved(displacement)``, refused when it changes a chord by more than `max_chord_change`.

        Raises
        ------
        StepTooLarge
            Naming the chord and its change, with the factor the step would have to
            shrink by (a displacement proportional to the step).
        BoundaryError
            For an invalid new boundary (`Boundary.moved`).
        """
        # A linearly implicit step (semi-implicit surface tension) is stable at any size and
        # may relax a bump in one step: only its validity is checked.
        if self.max_chord_change > 0 and not self.rhs_uses_dt:
            i, rho = boundary.chord_change(displacement)
            if rho > self.max_chord_change and math.isfinite(rho):
                raise StepTooLarge(f"would change chord A{i}A{i + 1} by {rho:.2g} times its length "
                                   f"(numerics.max_chord_change = {self.max_chord_change:g})",
                                   factor=self.max_chord_change / rho)
        return boundary.moved(displacement)


class ForwardEuler(Integrator):
    """Forward Euler (27): A_iⁿ⁺¹ = A_iⁿ + Δt (v_hⁿ(A_iⁿ)·ν_i) ν_i. Order 1, one solve a step."""

    explicit_limit = 1.43
    name = "euler"
    order = 1
    stages = 1
    linearly_implicit = True

    def _step_impl(self, h):
        F = self.rhs(self.t, self.boundary, h)
        self.boundary = self._move(self.boundary, h * F)
        return True, None, h


def chord_limit(value) -> float:
    """``numerics.max_chord_change`` checked: a finite number >= 0 (0 switches the limit off).

    Raises
    ------
    ParameterError
        Naming ``numerics.max_chord_change``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ParameterError(f"numerics.max_chord_change must be a number >= 0 (0 switches the check off), "
                             f"got {value!r}")
    return float(value)
