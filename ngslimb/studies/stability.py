"""Measuring the largest stable time step of an integrator (SPEC §4.3, §5).

The motion (12) with surface tension p = γκ (9) is a stiff ODE in the points A0…AM:
a grid-scale wave of Γ1 relaxes at a rate ∝ γ/(μh), so an explicit integrator is
stable only for Δt below a limit ∝ μh/γ (SPEC §4.3). The pieces here measure it:

- the case: the perturbed semicircle r(θ) = R0 (1 + ε cos(k (θ + π/2))) with S = 0,
  so that the shape only relaxes (:func:`make_scene`);
- the measures: grid-scale roughness ρ (:func:`roughness`, :func:`roughness_rms`) and
  the wave amplitude (:func:`wave`);
- the criterion (:func:`is_stable`) applied to one run of :data:`N_STEPS` steps
  (:func:`trial`);
- the bracketing search in log Δt (:func:`search`), for any ``run(dt)``, and the same as a
  generator (:func:`search_steps`) for drivers that run many searches at once.

``examples/stability.py`` runs them over h, γ and the integrators and reports.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ..accuracy.driver import simulate
from ..curve.shapes import semicircle
from ..mesh.domain import matched_n_axis
from ..scene.scene import Scene

__all__ = [
    "R0", "EPS", "MODE", "MU", "S", "MAXH", "N_STEPS", "K_LAST", "FLOOR", "BRACKET", "DEPTH", "SEMI",
    "n_axis", "make_scene", "roughness", "roughness_rms", "wave", "is_stable", "trial", "trial_job", "search",
    "search_steps", "drive",
]

# The case: a perturbed semicircle with S = 0 leaves a single time scale μR0/γ.
R0, EPS, MODE = 1.0, 0.02, 8
MU, S = 1.0, 0.0
#: Interior mesh size, graded from the chords: the limit is set by the boundary-scale
#: modes, which decay within ~h of Γ1, and a uniform mesh of size h costs ~6× a solve at M = 256.
MAXH = 0.25

# The criterion
N_STEPS = 20  #: steps of a trial run
K_LAST = 5  #: "ρ not growing over the last K_LAST steps"
#: ρ_N below FLOOR ρ_0 counts as relaxed, whatever its last steps do: there ρ only
#: wanders at its round-off level (~4e−8 at M = 64).
FLOOR = 1e-3

# The search
BRACKET = 1.4  #: bracketing factor around the guess
DEPTH = 2  #: bisections in log Δt once bracketed: the bracket closes to BRACKET^(1/4) ≈ 1.09

#: Integrator column of forward Euler with Bänsch's semi-implicit surface tension.
SEMI = "euler+semi-implicit"


# The case
def n_axis(M: int) -> int:
    """Edges on Γ2 as long as the chords of the unit semicircle of M chords (|Γ2| = 2)."""

    return matched_n_axis(semicircle(M=M), at_least=2)


def make_scene(M: int, gamma: float = 1.0, integrator: str = "euler", dt: float = 0.01, t_end: float = 0.2,
               surface_tension: str = "explicit", maxh=MAXH, **numerics) -> Scene:
    """The perturbed semicircle (ε = :data:`EPS`, k = :data:`MODE`, μ = :data:`MU`, S = 0) at M chords.

    Parameters
    ----------
    M : int
        Chords of Γ1; h = π/M.
    gamma : float
        Surface tension γ.
    integrator, dt, t_end, surface_tension, maxh
        Scene numerics; maxh "auto" is the uniform mesh of size h.
    **numerics
        Further scene numerics (e.g. rtol, atol).

    Returns
    -------
    Scene
    """
    return Scene(
        "stability",
        shape={"kind": "perturbed-semicircle", "M": M, "R0": R0, "amplitude": EPS, "mode": MODE},
        physics={"mu": MU, "S": S, "gamma": gamma},
        # The wave check and the chord limit off: the trials run their steps through and the
        # criterion judges them; the paper's preset: the integrator at dt, whatever it is.
        numerics={"preset": "paper", "dt": dt, "t_end": t_end, "n_axis": n_axis(M), "maxh": maxh,
                  "integrator": integrator, "surface_tension": surface_tension, "wave_check": False,
                  "max_chord_change": 0, **numerics},
    )


# Measures
def _d2r(points: np.ndarray) -> np.ndarray:
    """Second differences r_{i+1} − 2r_i + r_{i−1} of the radius r_i = |A_i|, i = 1…M−1."""
    r = np.linalg.norm(points, axis=1)
    return r[2:] - 2 * r[1:-1] + r[:-2]


def roughness(points: np.ndarray) -> float:
    """Grid-scale roughness ρ = max_i |r_{i+1} − 2r_i + r_{i−1}|, r_i = |A_i|.

    A smooth wave of mode k contributes ~ε k² h² R0; a saw-tooth r_i = R (1 + a (−1)^i)
    contributes 4 a R, which is what an unstable step makes grow.

    Parameters
    ----------
    points : ndarray, shape (M + 1, 2)

    Returns
    -------
    float
    """
    return float(np.abs(_d2r(points)).max())


def roughness_rms(points: np.ndarray) -> float:
    """RMS of r_{i+1} − 2r_i + r_{i−1} over i = 1…M−1; points of shape (M + 1, 2)."""
    return float(np.sqrt(np.mean(_d2r(points) ** 2)))


def wave(points: np.ndarray) -> float:
    """Amplitude of the shape's deviation from a circle, max_i |r_i − mean r|; points (M + 1, 2)."""
    r = np.linalg.norm(points, axis=1)
    return float(np.abs(r - r.mean()).max())


# The criterion and one trial run
def is_stable(rho: Sequence[float], finished: bool = True, k_last: int = K_LAST, floor: float = FLOOR) -> bool:
    """Whether a run with roughness history ρ_0…ρ_N counts as stable.

    Stable: the run finished, and at the end ρ is neither above its start nor growing
    over the last `k_last` steps, ρ_N ≤ ρ_0 and (ρ_N ≤ ρ_{N−k_last} or ρ_N ≤ floor ρ_0).
    The second condition catches runs just above the limit, in which the decaying
    smooth wave hides the growing saw-tooth for ~10 steps.

    Parameters
    ----------
    rho : sequence of float, length N + 1
        :func:`roughness` of every saved boundary, the initial one first.
    finished : bool
        The run reached its end time (no self-intersection, point across the axis,
        pinch-off or solver failure).
    k_last : int
        Steps over which ρ must not grow.
    floor : float
        Below ``floor * rho[0]`` the shape has relaxed and ρ's last steps do not matter.

    Returns
    -------
    bool
    """
    k = max(0, len(rho) - 1 - k_last)
    return bool(finished and rho[-1] <= rho[0] and (rho[-1] <= rho[k] or rho[-1] <= floor * rho[0]))


def trial(M: int, gamma: float, column: str, dt: float, maxh=MAXH, nsteps: int = N_STEPS) -> dict:
    """`nsteps` steps of size dt on :func:`make_scene`, judged by :func:`is_stable`.

    Parameters
    ----------
    M : int
        Chords of Γ1.
    gamma : float
        Surface tension γ.
    column : str
        Integrator name, or :data:`SEMI` for forward Euler with semi-implicit surface tension.
    dt : float
        Step size; the run ends at T = nsteps dt.
    maxh : float or "auto"
        Interior mesh size.
    nsteps : int
        Steps of the run.

    Returns
    -------
    dict
        The run record: ``M``, ``h``, ``gamma``, ``integrator`` (the column), ``maxh``,
        ``dt``, ``T``, ``status``, ``nsteps``, ``nsolves``, ``rho0``, ``rho_end``,
        ``rho_before`` (ρ_{N−K_LAST}), ``wave0``, ``wave_end``, ``area_change``
        (|Ω_N| / |Ω_0| − 1), ``stable``, ``wall_s``, ``message`` ("" if finished).
    """
    semi = column == SEMI
    sc = make_scene(M, gamma, "euler" if semi else column, dt, nsteps * dt,
                    surface_tension="semi-implicit" if semi else "explicit", maxh=maxh)
    res = simulate(sc)
    rho = [roughness(b) for b in res.boundaries]
    finished = res.status == "finished"
    k = max(0, len(rho) - 1 - K_LAST)
    return {
        "M": M, "h": math.pi / M, "gamma": gamma, "integrator": column, "maxh": maxh, "dt": dt, "T": nsteps * dt,
        "status": res.status, "nsteps": res.nsteps, "nsolves": res.nsolves, "rho0": rho[0], "rho_end": rho[-1],
        "rho_before": rho[k], "wave0": wave(res.boundaries[0]), "wave_end": wave(res.final_boundary),
        "area_change": float(res.area[-1] / res.area[0] - 1), "stable": is_stable(rho, finished),
        "wall_s": res.wall_time, "message": "" if finished else res.message,
    }


# The search
def search_steps(guess: float, *, factor: float = BRACKET, depth: int = DEPTH, cap: float | None = None,
                 max_bracket: int = 8):
    """The search of :func:`search` as a generator: it yields each Δt to try and is sent its record.

    For a driver that runs the trials of many searches at once (``examples/stability.py``
    on Dask): ``dt = next(g)``, then ``dt = g.send(record)`` until ``StopIteration``,
    whose ``value`` is the result of :func:`search`. The same trials in the same order
    as :func:`search`, which drives it one trial at a time.
    """
    runs, lo, hi = [], None, None

    def book(dt, r):
        nonlocal lo, hi
        runs.append(r)
        if r["stable"]:
            lo = dt if lo is None else max(lo, dt)
        else:
            hi = dt if hi is None else min(hi, dt)
        return r["stable"]

    first = cap if cap is not None else guess
    if book(first, (yield first)) and cap is not None:
        return {"dt_stable": lo, "dt_unstable": None, "capped": True, "runs": runs}
    for _ in range(max_bracket):
        if lo is not None and hi is not None:
            break
        dt = hi / factor if lo is None else lo * factor
        book(dt, (yield dt))
    if lo is not None and hi is not None:
        for _ in range(depth):
            dt = math.sqrt(lo * hi)
            book(dt, (yield dt))
    return {"dt_stable": lo, "dt_unstable": hi, "capped": False, "runs": runs}


def drive(steps, run: Callable[[float], dict]) -> dict:
    """Run a :func:`search_steps` generator to its end with ``run(dt) -> record``; its result."""
    dt = next(steps)
    while True:
        try:
            dt = steps.send(run(dt))
        except StopIteration as stop:
            return stop.value


def trial_job(job: dict) -> dict:
    """:func:`trial` of ``job["args"]`` (a dict of its arguments): a task for a sweep engine (it pickles)."""
    return trial(**job["args"])


def search(run: Callable[[float], dict], guess: float, *, factor: float = BRACKET, depth: int = DEPTH,
           cap: float | None = None, max_bracket: int = 8) -> dict:
    """Largest stable Δt of ``run(dt) -> {"stable": bool, ...}``: bracket, then bisect in log Δt.

    From `guess`, steps of ×`factor` (while stable) or ÷`factor` (while unstable) until
    a stable and an unstable Δt are both known, at most `max_bracket` more runs; then
    `depth` bisections at the geometric mean. With `cap`, the first run is at the cap,
    and if it is stable the search ends there (the limit is at least the cap);
    otherwise it brackets downwards from it.

    Parameters
    ----------
    run : callable
        ``run(dt)`` returns a record with key ``"stable"`` (e.g. :func:`trial` with the
        other arguments bound).
    guess : float
        First Δt (ignored when `cap` is given).
    factor : float
        Bracketing factor, > 1.
    depth : int
        Bisections once bracketed: the bracket closes to a ratio factor^(1/2^depth).
    cap : float, optional
        Largest Δt worth trying.
    max_bracket : int
        Most bracketing runs after the first.

    Returns
    -------
    dict
        ``dt_stable`` (largest Δt found stable, None if none), ``dt_unstable``
        (smallest found unstable; None when capped or none met), ``capped``, ``runs``
        (the records, in the order run).
    """
    return drive(search_steps(guess, factor=factor, depth=depth, cap=cap, max_bracket=max_bracket), run)
