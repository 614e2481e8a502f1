"""The integrators by name (``numerics.integrator``), and what a run asks of them.

Fixed step: ``"euler"`` (27), ``"heun"``, ``"ssprk3"``, ``"rk4"``, and the
extrapolated Euler schemes ``"ex2"``, ``"ex3"``. Adaptive, with error control on
the positions A_i: the embedded pairs ``"rk23"`` (Bogacki–Shampine 3(2)) and
``"rk45"`` (Dormand–Prince 5(4)), and the extrapolation pairs ``"ex12"``,
``"ex23"``. Euler and the extrapolation schemes are built from Euler steps alone, so
they take a linearly implicit Euler step as well as an explicit one
(``linearly_implicit = True``): with semi-implicit surface tension they are its
schemes of order 1, 2 and 3. ``INTEGRATORS`` maps names to classes; :func:`replay`
makes any of them step on given times (the companions of ``ngslimb.accuracy.estimate``).
This module does not import NGSolve.
"""

from __future__ import annotations

import numpy as np

from ..errors import BoundaryError, ParameterError
from ..registry import Registry
from .base import ForwardEuler, Integrator, check_first_step, check_positive, chord_limit
from .extrapolation import AdaptiveExtrapolation12, AdaptiveExtrapolation23, Extrapolation2, Extrapolation3
from .runge_kutta import RK4, SSPRK3, BogackiShampine23, DormandPrince45, Heun
from .step_control import RejectedTry

__all__ = ["INTEGRATORS", "replay", "get_integrator", "integrator_options", "chord_limit"]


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
    steps half as long (``ngslimb.accuracy.estimate``).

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
            except (BoundaryError, RejectedTry) as exc:
                return False, f"invalid step of h = {h_max:.3g} at t = {self.t:.6g}: {exc}", 0.0, None
            self.boundary = b_new
            return True, None, h_max, extra

    return Replay


def get_integrator(integrator) -> type[Integrator]:
    """An Integrator subclass from a name in ``INTEGRATORS`` or the class itself."""
    if isinstance(integrator, type) and issubclass(integrator, Integrator):
        return integrator
    return INTEGRATORS.lookup(integrator)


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
        given["rtol"] = check_positive("numerics.rtol", rtol)
    if atol is not None:
        given["atol"] = check_positive("numerics.atol", atol)
    if max_dt is not None:
        given["max_dt"] = check_positive("numerics.max_dt", max_dt, allow_inf=True)
    if first_step is not None:
        check_first_step(first_step)
    if not cls.adaptive:
        if first_step == "auto":
            raise ParameterError(f"numerics.first_step = 'auto' chooses an adaptive integrator's first try; "
                                 f"{cls.name!r} takes steps of numerics.dt")
        return {}
    return {"rtol": given.get("rtol", cls.rtol), "atol": given.get("atol", cls.atol),
            **({"max_dt": given["max_dt"]} if "max_dt" in given else {}),
            **({"first_step": first_step} if first_step not in (None, "given") else {})}
