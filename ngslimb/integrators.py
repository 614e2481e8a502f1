"""Time integrators for the boundary motion dA_i/dt = (v_h(A_i)·ν_i) ν_i (12), (27).

The state is the array of points A0…AM. A right-hand side ``rhs(t, boundary)``
returns the point velocities, shape (M + 1, 2); each call is one remesh and one
Stokes solve, so the number of calls (``nsolves``) is the cost of a run. A
right-hand side whose solve depends on the step it is taken for (semi-implicit
surface tension: a linearly implicit Euler step) says so with ``uses_dt = True``
and is called as ``rhs(t, boundary, dt)``. An integrator is a subclass of
:class:`Integrator` that writes only ``_step_impl``; the base class keeps the time
and the counters. Every state an integrator builds, stages included, is made with
:meth:`Boundary.moved`, which validates it and keeps A0 and AM on the axis x = 0.

Fixed step: ``"euler"`` (27), ``"heun"``, ``"ssprk3"``, ``"rk4"``, and the
extrapolated Euler schemes ``"ex2"``, ``"ex3"``. Adaptive, with error control on
the positions A_i: the embedded pairs ``"rk23"`` (Bogacki–Shampine 3(2)) and
``"rk45"`` (Dormand–Prince 5(4)), and the extrapolation pairs ``"ex12"``,
``"ex23"``. Euler and the extrapolation schemes are built from Euler steps alone, so
they take a linearly implicit Euler step as well as an explicit one
(``linearly_implicit = True``): with semi-implicit surface tension they are its
schemes of order 1, 2 and 3. ``INTEGRATORS`` maps names to classes. This module does
not import NGSolve.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .boundary import Boundary
from .errors import BoundaryError, ParameterError, StepTooLarge
from .registry import Registry

__all__ = [
    "replay",
    "Integrator",
    "ForwardEuler",
    "ExplicitRungeKutta",
    "Heun",
    "SSPRK3",
    "RK4",
    "StepControl",
    "EmbeddedRungeKutta",
    "BogackiShampine23",
    "DormandPrince45",
    "Extrapolation",
    "AdaptiveExtrapolation",
    "INTEGRATORS",
    "get_integrator",
    "integrator_options",
    "chord_limit",
]

RHS = Callable[[float, Boundary], np.ndarray]

# Smallest step an adaptive integrator may take, relative to max(1, |t|): far below
# any physical time scale, far above the spacing of floats near t.
MIN_STEP_REL = 1e-12
#: ``numerics.first_step`` of the adaptive integrators: "given" (numerics.dt is the first try) or "auto"
#: (chosen from the velocities at the start, :meth:`StepControl._choose_first`).
FIRST_STEPS = ("given", "auto")


def _first_step(value) -> str:
    """``numerics.first_step``, checked: one of :data:`FIRST_STEPS`."""
    if value not in FIRST_STEPS:
        raise ParameterError(f"numerics.first_step must be one of {list(FIRST_STEPS)}, got {value!r}")
    return value


def _positive(name: str, value, *, allow_inf: bool = False) -> float:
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

    def step(self, dt: float | None = None) -> tuple[bool, str | None]:
        """Advance by one step.

        Parameters
        ----------
        dt : float, optional
            Fixed step: the step size (default ``self.dt``; ``self.dt`` is not
            changed). Adaptive: an upper bound for this step (default no bound
            other than the proposal ``self.dt``), so ``step(min(stepper.dt,
            t_end - stepper.t))`` lands on `t_end`.

        Returns
        -------
        success : bool
        message : str or None
            Why the step failed (None on success). On failure t, boundary and
            nsteps are unchanged.
        """
        h = self._proposal() if dt is None else _positive("the step size dt", dt)
        landing = False
        if self.t_end is not None:
            left = self.t_end - self.t
            if left <= 0:
                return False, f"already at t_end = {self.t_end:.6g}"
            if h >= left:
                h, landing = left, True
        try:
            success, message, h_taken = self._step_impl(h)
        except StepTooLarge as exc:
            # A fixed step (an adaptive one retries smaller in `_controlled`): it fails as an
            # invalid stage does, with the step that would do.
            raise StepTooLarge(f"Δt = {h:.3g} {exc}: the step is not taken; {self._safe_step(h * exc.factor * 0.9)}",
                               exc.factor) from None
        if success:
            self.t = self.t_end if landing and h_taken == h else self.t + h_taken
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


class ExplicitRungeKutta(Integrator):
    """Fixed-step explicit Runge–Kutta method given by its Butcher tableau.

    Stage i is evaluated on ``boundary.moved(h Σ_j A[i, j] k_j)`` at time
    t + C[i] h, the new state is ``boundary.moved(h Σ_i B[i] k_i)``. Moving the
    ends back onto the axis is a linear projection that leaves the states on the
    axis unchanged, so applying it to every stage does not change the order.

    A subclass sets the class attributes ``A`` (s × s, strictly lower
    triangular), ``B`` (s,), ``C`` (s,), ``order`` and ``stages = s``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    def _stages(self, h: float, k1: np.ndarray) -> tuple[np.ndarray, Boundary]:
        """Stage derivatives K (s, M + 1, 2) from k1, and the boundary of the last stage.

        Raises BoundaryError if a stage boundary is invalid, which includes a stage
        built from non-finite derivatives (its points are not finite).
        """
        b, t = self.boundary, self.t
        K = np.empty((len(self.B),) + b.points.shape)
        K[0] = k1
        bi = b
        for i in range(1, len(self.B)):
            bi = self._move(b, h * np.tensordot(self.A[i, :i], K[:i], axes=1))
            K[i] = self.rhs(t + self.C[i] * h, bi, h)
        return K, bi

    def _step_impl(self, h):
        K, _ = self._stages(h, self.rhs(self.t, self.boundary, h))
        # A non-finite stage derivative makes the new points non-finite, and
        # Boundary.moved raises BoundaryError for them: fixed-step runs fail there.
        self.boundary = self._move(self.boundary, h * np.tensordot(self.B, K, axes=(0, 0)))
        return True, None, h


class Heun(ExplicitRungeKutta):
    """Heun's method, the explicit trapezoidal rule: order 2, two solves a step.

    k1 = F(tⁿ, Aⁿ), k2 = F(tⁿ + Δt, Aⁿ + Δt k1), Aⁿ⁺¹ = Aⁿ + Δt (k1 + k2)/2:
    the Euler step (27) followed by a trapezoidal correction.

    References
    ----------
    Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
    Springer 1993, §II.1 (Heun 1900).
    """

    explicit_limit = 1.44
    name = "heun"
    order = 2
    stages = 2
    A = np.array([[0.0, 0.0], [1.0, 0.0]])
    B = np.array([0.5, 0.5])
    C = np.array([0.0, 1.0])


class SSPRK3(ExplicitRungeKutta):
    """Shu–Osher third-order strong-stability-preserving Runge–Kutta: three solves a step.

    In Shu–Osher form, with E(A) = A + Δt F(A) a forward Euler step (27),

        A⁽¹⁾ = E(Aⁿ),  A⁽²⁾ = ¾ Aⁿ + ¼ E(A⁽¹⁾),  Aⁿ⁺¹ = ⅓ Aⁿ + ⅔ E(A⁽²⁾),

    i.e. the Butcher tableau c = (0, 1, ½), a21 = 1, a31 = a32 = ¼, b = (⅙, ⅙, ⅔).
    Each stage is a convex combination of Euler steps, so any property the Euler
    step keeps under a step-size limit (here: a non-self-intersecting Γ1, to the
    extent Euler keeps it) is kept under the same limit.

    References
    ----------
    Shu & Osher, "Efficient implementation of essentially non-oscillatory
    shock-capturing schemes", J. Comput. Phys. 77 (1988) 439–471.
    """

    explicit_limit = 1.82
    name = "ssprk3"
    order = 3
    stages = 3
    A = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.25, 0.25, 0.0]])
    B = np.array([1 / 6, 1 / 6, 2 / 3])
    C = np.array([0.0, 1.0, 0.5])


class RK4(ExplicitRungeKutta):
    """The classical fourth-order Runge–Kutta method: four solves a step.

    c = (0, ½, ½, 1), a21 = a32 = ½, a43 = 1, b = (⅙, ⅓, ⅓, ⅙).

    References
    ----------
    Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
    Springer 1993, §II.1 (Kutta 1901).
    """

    explicit_limit = 2.06
    name = "rk4"
    order = 4
    stages = 4
    A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]])
    B = np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6])
    C = np.array([0.0, 0.5, 0.5, 1.0])


class _Rejected(Exception):
    """A try that cannot be accepted whatever its error (an invalid stage, non-finite velocities)."""


class StepControl:
    """Error control on the points A_i for adaptive schemes (a mixin).

    Parameters
    ----------
    rtol, atol : float, optional
        Relative and absolute tolerances on the coordinates of A_i (defaults the
        class attributes ``rtol = 1e-5``, ``atol = 1e-7``).
    max_dt : float, optional
        Upper bound for every step (default none).
    controller : {"pi", "i"}, optional
        Step-size controller (default the class attribute ``controller``).

    Notes
    -----
    A try of size h is accepted when the scipy-style error norm

        ‖e‖ = RMS_j ( e_j / (atol + rtol · max(|y_j|, |ŷ_j|)) ) ≤ 1

    over all 2(M + 1) coordinates y_j of Aⁿ and ŷ_j of Aⁿ⁺¹, with e the scheme's
    error estimate (its x-components at A0 and AM are zero: the ends slide on the
    axis). The higher-order solution is kept (local extrapolation). With
    q = ``error_order`` and k = q + 1 the next step is
    h · min(max_factor, max(min_factor, factor)) with

    - ``"i"`` (HNW I §II.4, scipy): factor = safety · ‖e_n‖^(−1/k);
    - ``"pi"`` (Gustafsson 1991; Hairer & Wanner II §IV.2):
      factor = safety · ‖e_n‖^(−0.7/k) · ‖e_{n−1}‖^(0.4/k), ‖e_{n−1}‖ the norm of the
      last accepted step (at least 1e-4). The memory term damps the step-size
      oscillation of the "i" controller where the step is bounded by stability
      rather than accuracy (fast boundary relaxation), which costs rejections,
      i.e. wasted Stokes solves.

    A rejected try is retried with h · max(min_factor, safety · ‖e‖^(−1/k)); a
    try whose stage boundary is invalid (BoundaryError) or whose velocities are
    not finite is retried with h/2. After a rejection the accepted step does not
    propose a larger one. A step below ``1e-12 · max(1, |t|)`` fails.

    References
    ----------
    Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
    Springer 1993, §II.4 (error estimation and step size selection).
    Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
    Springer 1996, §IV.2 (PI step size control).
    Gustafsson, "Control theoretic techniques for stepsize selection in explicit
    Runge–Kutta methods", ACM Trans. Math. Softw. 17 (1991) 533–554.
    """

    adaptive = True
    # Defaults: at 1e-4 the controller, which sits on the stability boundary of a
    # stiff (capillary) run, leaves a saw-tooth of ~2 rtol in the points; 1e-5 makes
    # it 8x smaller for ~3 % more solves (examples/stability.py).
    rtol: float = 1e-5
    atol: float = 1e-7
    max_dt: float = math.inf
    controller: str = "pi"
    # scipy's (and HNW's) safety factor and bounds on the step ratio.
    safety = 0.9
    min_factor = 0.2
    max_factor = 10.0
    # Factor applied after an invalid stage or non-finite velocities: "halve or more".
    invalid_factor = 0.5

    def __init__(self, rhs: RHS, boundary: Boundary, t0: float = 0.0, dt: float = 1e-3, *,
                 t_end: float | None = None, rtol: float | None = None, atol: float | None = None,
                 max_dt: float | None = None, controller: str | None = None, max_chord_change: float | None = None,
                 first_step: str = "given"):
        super().__init__(rhs, boundary, t0, dt, t_end=t_end, max_chord_change=max_chord_change)
        self._init_control(rtol, atol, max_dt, controller, first_step)

    def _init_control(self, rtol, atol, max_dt, controller, first_step="given") -> None:
        # "auto": the first try is chosen on the first step (_choose_first); the given `dt` is not used.
        self._choose = _first_step(first_step) == "auto"
        self.rtol = _positive("numerics.rtol", self.rtol if rtol is None else rtol)
        self.atol = _positive("numerics.atol", self.atol if atol is None else atol)
        self.max_dt = _positive("numerics.max_dt", self.max_dt if max_dt is None else max_dt, allow_inf=True)
        controller = self.controller if controller is None else controller
        if controller not in ("i", "pi"):
            raise ParameterError(f"controller must be 'i' or 'pi', got {controller!r}")
        self.controller = controller
        self.dt = min(self.dt, self.max_dt)
        self._err_prev = 1.0

    def _proposal(self) -> float:
        # While the first try is still to be chosen, the given dt does not bound it.
        return math.inf if self._choose else self.dt

    def _choose_first(self, k1: np.ndarray, h_max: float) -> None:
        """Set the first try ``dt`` from the velocities k1 at the start (``first_step = "auto"``).

        Hairer, Nørsett & Wanner's starting step (§II.4), in the norm of the error
        control: with d0 = ‖y0‖, d1 = ‖k1‖, a trial Euler step h0 = 0.01 d0/d1 and
        d2 = ‖f(y0 + h0 k1) − k1‖ / h0, the first try is min(100 h0, (0.01 / max(d1, d2))^(1/(q+1))),
        q the error estimate's order: a step whose local error is about a hundredth of the
        tolerance, the controller taking it from there. One solve more than a given first
        try; a trial move that is not a valid boundary (a step far too large) halves h0.
        A given ``dt`` far below the step the tolerance allows costs a few steps of the
        controller's tenfold growth (three-bumps, curved P2 graded, M = 48, rk23 at 1e−3:
        13 steps from Δt = 1e−4, 9 from the chosen 7.8e−3) — but those small first steps
        also resolve the start more accurately than a loose rtol asks (there 6.1e−4 from the
        reference against 1.5e−3), which is why ``numerics.tol`` keeps the scene's ``dt``.
        """
        self._choose = False
        y = self.boundary.points

        def norm(v):  # the error control's norm, scaled at y
            return self._error_norm(v, y, y)

        d0, d1 = norm(y), norm(k1)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, h_max, self.max_dt)
        for _ in range(20):
            try:
                b1 = self._move(self.boundary, h0 * k1)
                break
            except (BoundaryError, StepTooLarge):
                h0 /= 2
        else:
            return  # no valid trial move: the given first try stays
        k2 = self.rhs(self.t + h0, b1, h0)
        if not np.all(np.isfinite(k2)):
            return
        d2 = norm(k2 - k1) / h0
        big = max(d1, d2)
        h1 = max(1e-6, h0 * 1e-3) if big <= 1e-15 else (0.01 / big) ** (1.0 / (self.error_order + 1))
        self.dt = min(100 * h0, h1, self.max_dt)

    def _error_norm(self, e: np.ndarray, y: np.ndarray, y_new: np.ndarray) -> float:
        e = np.array(e, dtype=float)
        e[[0, -1], 0] = 0.0
        scale = self.atol + self.rtol * np.maximum(np.abs(y), np.abs(y_new))
        return float(np.sqrt(np.mean((e / scale) ** 2)))

    def _growth(self, err: float) -> float:
        """Step ratio after an accepted try of error norm `err` ≤ 1."""
        if err == 0.0:
            return self.max_factor
        k = self.error_order + 1
        if self.controller == "pi":
            factor = self.safety * err ** (-0.7 / k) * self._err_prev ** (0.4 / k)
        else:
            factor = self.safety * err ** (-1.0 / k)
        return min(self.max_factor, max(self.min_factor, factor))

    def _controlled(self, h_max: float, attempt):
        """Tries of size ≤ h_max until one passes; ``attempt(h) -> (boundary, error norm, extra)``.

        `attempt` raises BoundaryError or _Rejected for a try that is invalid whatever
        its error. Returns ``(success, message, h, extra)``; on success the new
        boundary and the next proposal ``dt`` are set.
        """
        t = self.t
        # A bound below the proposal (the caller landing on t_end) is used as it is.
        capped = h_max < self.dt
        h = min(self.dt, h_max)
        # Below the minimum step, a request is the rounding remnant of t_end − t:
        # one try of that size, not a failure.
        h_min = min(MIN_STEP_REL * max(1.0, abs(t)), h_max)
        rejected, reason = False, None
        while True:
            if h < h_min:
                return False, f"step size fell below {h_min:.3g} at t = {t:.6g} (last rejection: {reason})", 0.0, None
            try:
                b_new, err, extra = attempt(h)
            except StepTooLarge as exc:
                # Shortened to what the chords allow (the move is about proportional to h).
                reason = f"h = {h:.3g} {exc}"
                self.nrejected += 1
                rejected, h = True, h * self.safety * exc.factor
                continue
            except (BoundaryError, _Rejected) as exc:
                what = "invalid stage boundary" if isinstance(exc, BoundaryError) else "rejected"
                reason = f"{what} for h = {h:.3g}: {exc}"
                self.nrejected += 1
                rejected, h = True, h * self.invalid_factor
                continue
            if err <= 1.0:
                break
            reason = f"error norm {err:.3g} > 1 for h = {h:.3g}"
            self.nrejected += 1
            rejected = True
            h *= max(self.min_factor, self.safety * err ** (-1.0 / (self.error_order + 1)))
        factor = self._growth(err)
        if rejected:
            factor = min(1.0, factor)
        proposal = h * factor
        if capped and not rejected and factor >= 1.0:
            # A step shortened by the caller that passed with margin says nothing
            # against the earlier proposal: keep it rather than shrink towards h.
            proposal = max(proposal, self.dt)
        self.dt = min(proposal, self.max_dt)
        self._err_prev = max(err, 1e-4)
        self.boundary = b_new
        return True, None, h, extra


class EmbeddedRungeKutta(StepControl, ExplicitRungeKutta):
    """Adaptive explicit Runge–Kutta pair with error control on the points A_i (see `StepControl`).

    Parameters
    ----------
    rhs, boundary, t0, dt, t_end
        As for :class:`Integrator`; `dt` is the size of the first try (the
        scene's ``numerics.dt``).
    rtol, atol, max_dt, controller
        As for :class:`StepControl`.

    Notes
    -----
    The error estimate is e = h Σ E_i k_i, the difference of the embedded solutions.
    A subclass sets ``A``, ``B``, ``C`` (the higher-order solution), ``E``,
    ``order``, ``error_order``, ``stages`` and ``fsal``. The pairs here are FSAL
    (``fsal = True``: A[-1] = B, C[-1] = 1): the last stage is evaluated on the new
    state, and the new ``boundary`` is that very stage object, so a caller can match
    it with the solve done on it. Its derivative starts the next step only if
    ``boundary`` (and ``t``) are still those of the last stage (``is``); a caller
    that replaces ``boundary`` pays one more solve.
    """

    fsal: bool = False
    E: np.ndarray  # error weights b − b̂ (length of B)
    # (boundary, t, derivative) of the last stage of an FSAL step, or of a failed step's start.
    _cache: tuple[Boundary, float, np.ndarray] | None = None

    def _step_impl(self, h_max):
        b, t = self.boundary, self.t
        y = b.points
        # The derivative at the current state is reused only for the very object it
        # was computed on: a boundary replaced by the caller gets a fresh solve.
        if self._cache is not None and self._cache[0] is b and self._cache[1] == t:
            k1 = self._cache[2]
        else:
            k1 = self.rhs(t, b, min(self.dt, h_max))
            if not np.all(np.isfinite(k1)):
                return False, f"non-finite velocities on the current boundary at t = {t:.6g}", 0.0
            # Kept for a retry after a failed step, which leaves b and t as they are.
            self._cache = (b, t, k1)
        if self._choose:
            self._choose_first(k1, h_max)

        def attempt(h):
            K, b_last = self._stages(h, k1)
            if not np.all(np.isfinite(K[-1])):
                # Earlier non-finite stages already failed in Boundary.moved.
                raise _Rejected("non-finite velocities at the last stage")
            b_new = b_last if self.fsal else self._move(b, h * np.tensordot(self.B, K, axes=(0, 0)))
            return b_new, self._error_norm(h * np.tensordot(self.E, K, axes=(0, 0)), y, b_new.points), K[-1]

        ok, message, h, k_last = self._controlled(h_max, attempt)
        if ok:
            self._cache = (self.boundary, t + h, k_last) if self.fsal else None
        return ok, message, h

    def step(self, dt: float | None = None) -> tuple[bool, str | None]:
        success, message = super().step(dt)
        # The cache was keyed on t + h; Integrator.step may have set t = t_end exactly.
        if success and self._cache is not None:
            self._cache = (self._cache[0], self.t, self._cache[2])
        return success, message


class BogackiShampine23(EmbeddedRungeKutta):
    """Bogacki–Shampine 3(2) pair, FSAL: three solves a step, order 3 with local extrapolation.

    c = (0, ½, ¾, 1); a21 = ½, a32 = ¾, a4j = b = (2/9, 1/3, 4/9, 0);
    b̂ = (7/24, 1/4, 1/3, 1/8) (order 2); E = b − b̂ = (5/72, −1/12, −1/9, 1/8).
    Cheaper per step than "rk45"; the better choice for loose tolerances.

    References
    ----------
    Bogacki & Shampine, "A 3(2) pair of Runge–Kutta formulas", Appl. Math. Lett. 2
    (1989) 321–325. Coefficients as in scipy's ``RK23``.
    """

    name = "rk23"
    order = 3
    error_order = 2
    stages = 3
    fsal = True
    A = np.array([
        [0, 0, 0, 0],
        [1 / 2, 0, 0, 0],
        [0, 3 / 4, 0, 0],
        [2 / 9, 1 / 3, 4 / 9, 0],
    ])
    B = np.array([2 / 9, 1 / 3, 4 / 9, 0])
    C = np.array([0, 1 / 2, 3 / 4, 1])
    E = np.array([5 / 72, -1 / 12, -1 / 9, 1 / 8])


class DormandPrince45(EmbeddedRungeKutta):
    """Dormand–Prince 5(4) pair (DOPRI5), FSAL: six solves a step, order 5 with local extrapolation.

    c = (0, 1/5, 3/10, 4/5, 8/9, 1, 1); the seventh stage is the new state, so
    its derivative starts the next step. E = b − b̂ with b̂ the fourth-order
    weights (HNW I Table 5.2).

    References
    ----------
    Dormand & Prince, "A family of embedded Runge–Kutta formulae", J. Comput.
    Appl. Math. 6 (1980) 19–26. Hairer, Nørsett & Wanner, *Solving Ordinary
    Differential Equations I*, 2nd ed., Springer 1993, §II.5, Table 5.2.
    Coefficients as in scipy's ``RK45``.
    """

    name = "rk45"
    order = 5
    error_order = 4
    stages = 6
    fsal = True
    A = np.array([
        [0, 0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0, 0],
        [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0],
    ])
    B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
    C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1])
    E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])


class Extrapolation(Integrator):
    """Richardson extrapolation of Euler steps (27): order p from p rows of Euler steps.

    Row j makes n_j Euler steps of size h/n_j from Aⁿ (the harmonic sequence
    n = 1, 2, …, p); the Aitken–Neville table

        T_{j,l} = T_{j,l−1} + (T_{j,l−1} − T_{j−1,l−1}) / (n_j / n_{j−l+1} − 1)

    gives T_{p,p}, of order p: the global error of Euler's method has an expansion in
    powers of h (Gragg), whose terms the table removes one by one. Because it is
    built from Euler steps alone, the same holds when each step is the linearly
    implicit Euler step of semi-implicit surface tension (a one-step method with an
    increment smooth in h, ``linearly_implicit = True``): this is the linearly
    implicit extrapolation method of Deuflhard (LIMEX), with the Stokes solve as the
    linear system. Its stability function on the negative real axis stays below 1 in
    modulus and tends to 0 (for p = 2: 2/(1 − z/2)² − 1/(1 − z)), so the large stable
    steps of semi-implicit Euler are kept. With an explicit Euler step it is an
    explicit scheme of order p (stability interval that of RK2, RK3).

    Cost per step: Σ n_j solves (3 for p = 2, 6 for p = 3); with a right-hand side
    that does not depend on the step size the first solve is shared by all rows
    (2 and 4: ``stages``).

    References
    ----------
    Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed., Springer
    1996, §IV.9 (linearly implicit extrapolation). Deuflhard, "Recent progress in
    extrapolation methods for ordinary differential equations", SIAM Review 27 (1985)
    505–535.
    """

    linearly_implicit = True
    sequence: tuple = (1, 2)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # The order is the number of rows; the first solve is shared by all rows.
        cls.order = len(cls.sequence)
        cls.stages = 1 + sum(n - 1 for n in cls.sequence)

    def _euler_row(self, h: float, n: int, k0: np.ndarray | None) -> np.ndarray:
        """The points after n Euler steps of size h/n from the current state; k0: the first velocity."""
        b, H = self.boundary, h / n
        for m in range(n):
            F = k0 if m == 0 and k0 is not None else self.rhs(self.t + m * H, b, H)
            b = self._move(b, H * F)
        return b.points

    def _table(self, h: float, k0: np.ndarray | None) -> list[list[np.ndarray]]:
        """The Aitken–Neville table T[j][l] of point arrays."""
        seq = self.sequence
        T = []
        for j, n in enumerate(seq):
            row = [self._euler_row(h, n, k0)]
            for ell in range(1, j + 1):
                row.append(row[ell - 1] + (row[ell - 1] - T[j - 1][ell - 1]) / (n / seq[j - ell] - 1))
            T.append(row)
        return T

    def _first(self, h: float) -> np.ndarray | None:
        """The velocity at the current state, shared by all rows when the solve does not depend on h."""
        return None if self.rhs_uses_dt else self.rhs(self.t, self.boundary, h)

    def _step_impl(self, h):
        T = self._table(h, self._first(h))
        self.boundary = self._move(self.boundary, T[-1][-1] - self.boundary.points)
        return True, None, h


class Extrapolation2(Extrapolation):
    """Extrapolated Euler of order 2: 2 T_{2,1} − T_{1,1} (two half steps against one step)."""

    explicit_limit = 1.44
    name = "ex2"
    sequence = (1, 2)


class Extrapolation3(Extrapolation):
    """Extrapolated Euler of order 3, sequence 1, 2, 3."""

    explicit_limit = 1.82
    name = "ex3"
    sequence = (1, 2, 3)


class AdaptiveExtrapolation(StepControl, Extrapolation):
    """Extrapolated Euler with step control: T_{p,p} kept, ‖T_{p,p} − T_{p,p−1}‖ controlled.

    The difference estimates the error of T_{p,p−1}, of order p − 1
    (``error_order``); the step is chosen as for the embedded pairs (`StepControl`).
    An invalid Euler sub-step (BoundaryError) is a rejection.

    With linearly implicit steps on a stiff relaxation whose equilibrium moves, the
    estimate of the 2(1) pair is the Euler lag h|G'|/2 of T_{2,1} (T_{2,2} itself lags
    by O(|G'|/λ)), so it keeps h λ small at tight tolerances; the 3(2) pair's estimate
    T_{3,3} − T_{3,2} is O(|G'|/λ) there and takes steps several times longer
    (tests/test_integrators.py).

    Parameters
    ----------
    rhs, boundary, t0, dt, t_end
        As for :class:`Integrator`; `dt` is the size of the first try.
    rtol, atol, max_dt, controller
        As for :class:`StepControl`.
    """

    def _step_impl(self, h_max):
        b = self.boundary
        k0 = self._first(min(self.dt, h_max))
        if k0 is not None and not np.all(np.isfinite(k0)):
            return False, f"non-finite velocities on the current boundary at t = {self.t:.6g}", 0.0
        if self._choose:
            if k0 is None:  # a solve that depends on h (semi-implicit tension): the given first try
                self._choose = False
            else:
                self._choose_first(k0, h_max)

        def attempt(h):
            T = self._table(h, k0)
            b_new = self._move(b, T[-1][-1] - b.points)
            return b_new, self._error_norm(T[-1][-1] - T[-1][-2], b.points, b_new.points), None

        ok, message, h, _ = self._controlled(h_max, attempt)
        return ok, message, h


class AdaptiveExtrapolation12(AdaptiveExtrapolation):
    """Extrapolated Euler 2(1): order 2, error estimate T_{2,2} − T_{2,1}."""

    name = "ex12"
    error_order = 1
    sequence = (1, 2)


class AdaptiveExtrapolation23(AdaptiveExtrapolation):
    """Extrapolated Euler 3(2): order 3, error estimate T_{3,3} − T_{3,2}."""

    name = "ex23"
    error_order = 2
    sequence = (1, 2, 3)


#: Integrators by name (``numerics.integrator``).
INTEGRATORS = Registry("numerics.integrator", [
    ForwardEuler, Heun, SSPRK3, RK4, Extrapolation2, Extrapolation3,
    BogackiShampine23, DormandPrince45, AdaptiveExtrapolation12, AdaptiveExtrapolation23,
])


def replay(integrator, times) -> type[Integrator]:
    """`integrator` stepping from one of `times` to the next, without step control.

    For an adaptive pair every step is accepted as it is (its propagated solution,
    first-same-as-last reuse included), so replaying a run's accepted times
    reproduces it; replaying them with every step halved gives the same scheme on
    steps half as long (``ngslimb.estimate``).

    Parameters
    ----------
    integrator : str or Integrator subclass
    times : sequence of float
        Increasing times t0 < t1 < …; the run steps to each in turn (and to its t_end).

    Returns
    -------
    Integrator subclass
        ``adaptive`` in the sense of choosing its own steps (the run's schedule then
        follows it); the tolerances of an adaptive pair are kept but not used.
    """
    cls = get_integrator(integrator)
    T = np.asarray(times, dtype=float)

    class Replay(cls):
        name = f"{cls.name} on given times"
        adaptive = True
        rtol = getattr(cls, "rtol", 1e-5)
        atol = getattr(cls, "atol", 1e-7)

        def __init__(self, rhs, boundary, t0=0.0, dt=1e-3, *, t_end=None, max_chord_change=None, **tolerances):
            # The given steps are taken as they are (a companion of a run must step where the run
            # stepped): only the validity of each new boundary is checked, whatever chord limit
            # the run's numerics ask for.
            # ... and the first of them too (no first try to choose).
            tolerances = {k: v for k, v in tolerances.items() if k != "first_step"}
            super().__init__(rhs, boundary, t0=t0, dt=dt, t_end=t_end, max_chord_change=0.0,
                             **(tolerances if cls.adaptive else {}))

        def step(self, dt=None):
            later = T[T > self.t * (1 + 1e-13) + 1e-300]
            h = (later[0] if len(later) else self.t_end) - self.t
            if cls.adaptive:
                self.dt = h  # the try is the given step (the pair's stage solves may need its size)
            return super().step(h if dt is None else min(h, dt))

        def _controlled(self, h_max, attempt):
            """The given step, accepted whatever its error estimate."""
            try:
                b_new, _, extra = attempt(h_max)
            except (BoundaryError, _Rejected) as exc:
                return False, f"invalid step of h = {h_max:.3g} at t = {self.t:.6g}: {exc}", 0.0, None
            self.boundary = b_new
            return True, None, h_max, extra

    return Replay


def get_integrator(integrator) -> type[Integrator]:
    """An Integrator subclass from a name in ``INTEGRATORS`` or the class itself."""
    if isinstance(integrator, type) and issubclass(integrator, Integrator):
        return integrator
    return INTEGRATORS.lookup(integrator)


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


def integrator_options(integrator, rtol=None, atol=None, max_dt=None, first_step=None) -> dict:
    """The keyword options to pass to an integrator class, validated.

    Parameters
    ----------
    integrator : str or Integrator subclass
        As for :func:`get_integrator`.
    rtol, atol, max_dt : float, optional
        The scene's ``numerics.rtol``, ``numerics.atol``, ``numerics.max_dt``. Each
        given value must be positive and finite (``max_dt`` may be inf), whatever
        the integrator, so a bad scene fails early.
    first_step : {"given", "auto"}, optional
        ``numerics.first_step``: "auto" (adaptive integrators only) chooses the first
        try from the velocities at the start instead of taking ``numerics.dt``.

    Returns
    -------
    dict
        ``{}`` for a fixed-step integrator (tolerances do not apply); for an
        adaptive one ``{"rtol": ..., "atol": ...}`` (the class defaults where not
        given) plus ``"max_dt"`` if given. Use as ``cls(rhs, b, t0=..., dt=..., **options)``.

    Raises
    ------
    ParameterError
        Naming ``numerics.rtol``, ``numerics.atol`` or ``numerics.max_dt``.
    """
    cls = get_integrator(integrator)
    given = {}
    if rtol is not None:
        given["rtol"] = _positive("numerics.rtol", rtol)
    if atol is not None:
        given["atol"] = _positive("numerics.atol", atol)
    if max_dt is not None:
        given["max_dt"] = _positive("numerics.max_dt", max_dt, allow_inf=True)
    if first_step is not None:
        _first_step(first_step)
    if not cls.adaptive:
        if first_step == "auto":
            raise ParameterError(f"numerics.first_step = 'auto' chooses an adaptive integrator's first try; "
                                 f"{cls.name!r} takes steps of numerics.dt")
        return {}
    return {"rtol": given.get("rtol", cls.rtol), "atol": given.get("atol", cls.atol),
            **({"max_dt": given["max_dt"]} if "max_dt" in given else {}),
            **({"first_step": first_step} if first_step not in (None, "given") else {})}
