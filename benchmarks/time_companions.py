"""Cheaper time companions, measured against the halved steps ``numerics.estimate`` uses.

Three-bumps in the accurate family of ``numerics.tol`` to t = 0.18 at M = 48, 96 and
rtol 1e−3 … 1e−5 (atol rtol/100). The true time error of a run is its distance (points to
the quintic curve, ``ngslimb.accuracy.estimate``) to the same run at rtol 1e−8. Time estimates:

* ``halved``: the run's steps halved (``estimate.fine_times``), d / (1 − 2^−p);
* ``doubled``: every other one of the run's step times, d / (2^p − 1), half the cost;
* ``mini`` / ``th2-uniform``: a cheaper discretisation (MINI on the polygon, or TH2 on
  uniform meshes) on the run's points, replayed on the run's steps and on halved steps:
  the distance of those two, d / (1 − 2^−p).

With ``--halvings`` (at M = 24 … 96), the halved-step companion as the result instead: the run, and its
steps halved one, two and three times (h, h/2, h/4, h/8, replayed on the run's step
times). It prints the ratios of the successive distances d(h/2, h/4) / d(h, h/2) and
d(h/4, h/8) / d(h/2, h/4) (2^−p where the error is the scheme's), the h run's error
against the h/8 run, and the h/2 run's estimate from the pair (h, h/2), d / (2^p − 1),
against its distance to the h/8 run.

With ``--local``, the adaptive pair's own local error estimates as a time estimate (free:
the pair computes them): their sum over the accepted steps up to each saved time (the
largest point move of h Σ E_i k_i), against the true time error there (the distance to
the same run at rtol 1e−8), at M = 24 and 48, rtol 1e−3.

With ``--loosened``, a companion that is the same adaptive run at a looser tolerance (rtol
and atol × 8 and × 64, its own steps: cheaper where the steps are accuracy-limited, and
stable where they are not): for a pair whose global error follows rtol^r, the run's
time error is d(run, ×8) / (8^r − 1). Printed at every estimated time, against the true
time error there: the estimate with r = ⅔ (the middle of the 0.5–0.8 measured on the
semicircle) and with r fitted from the three runs, 8^r = d(×8, ×64) / d(run, ×8) (kept
within 1.5 … 16), at M = 48, rtol 1e−3 and 1e−4.

Run::

    python benchmarks/time_companions.py [--halvings | --local | --loosened]

Prints one line per run: its true time error and each estimate (×: estimate / true).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import numpy as np

import ngslimb as nl
from ngslimb.accuracy.estimate import _distances, _states, _times, fine_times
from ngslimb.accuracy.tol import FAMILY
from ngslimb.stepping.integrator import replay
from ngslimb.stepping.runge_kutta import BogackiShampine23

CHEAPER = {"mini": {"numerics.element": "mini", "numerics.order": 1, "numerics.curved": False,
                    "numerics.curvature": "spline", "numerics.kappa_at": "nodes", "numerics.mesh_size": "uniform"},
           "th2-uniform": {"numerics.mesh_size": "uniform"}}
RUNS = [(48, 1e-3), (48, 1e-4), (96, 1.25e-4), (96, 1e-5)]
HALVINGS = [(24, 1e-3), (48, 1e-3), (48, 1e-4), (96, 1.25e-4)]
LOCAL = [(24, 1e-3), (48, 1e-3)]
LOOSENED = [(48, 1e-3), (48, 1e-4)]
LOOSER = 8.0  # each looser companion's rtol over the last one's


def every_other(T) -> np.ndarray:
    """Every other step time of a run, its last kept: its steps doubled."""
    T = np.asarray(T, dtype=float)
    return np.r_[T[:-1:2], T[-1]] if len(T) > 2 else T


def bumps(M: int, rtol: float):
    """Three-bumps in the accurate family to t = 0.18 at M points and rtol (atol rtol/100), every step saved."""
    return nl.scenes.load("three-bumps").with_values(
        {**FAMILY, "numerics.t_end": 0.18, "shape.M": M, "numerics.rtol": rtol, "numerics.atol": rtol / 100,
         "output.save_every": 1})


def replaying(scene, res):
    """`scene` to exactly `res`'s last time, without an estimate: for replays of `res`'s steps."""
    return scene.with_values({"numerics.estimate": "none", "numerics.t_end": float(res.t_all[-1])})


def reference(scene, res):
    """The same run at rtol 1e-8: its distance to `res` is `res`'s true time error."""
    return nl.simulate(replaying(scene, res).with_values({"numerics.rtol": 1e-8, "numerics.atol": 1e-10}))


def measure(M: int, rtol: float) -> str:
    scene = bumps(M, rtol)
    res = nl.simulate(scene)
    integ = scene.compose().integrator
    p = integ.order
    K = _times(res)
    t = res.t[K]
    main = [res.boundary_at(k) for k in K]
    fixed = replaying(scene, res)
    ref = reference(scene, res)
    true = float(_distances([ref.final_boundary], [main[-1]])[0])
    line = f"M = {M}, rtol = {rtol:g}: {res.nsteps} steps, true time error {true:.3g}"
    for name, times, R in (("halved", fine_times(res.t_all), 2.0**-p), ("doubled", every_other(res.t_all), 2.0**p)):
        t0 = time.perf_counter()
        r = nl.simulate(fixed, integrator=replay(integ, times))
        est = float(_distances(main[-1:], _states(r, t[-1:]))[0]) / abs(1 - R)
        line += f"; {name} {est:.3g} ({est / true:.2f}×, {time.perf_counter() - t0:.1f} s, {r.status})"
    for name, values in CHEAPER.items():
        cheap = fixed.with_values(values)
        t0 = time.perf_counter()
        a = nl.simulate(cheap, integrator=replay(integ, res.t_all))
        b = nl.simulate(cheap, integrator=replay(integ, fine_times(res.t_all)))
        est = float(_distances(_states(b, t[-1:]), _states(a, t[-1:]))[0]) / (1 - 2.0**-p)
        line += f"; {name} {est:.3g} ({est / true:.2f}×, {time.perf_counter() - t0:.1f} s, {a.status}/{b.status})"
    return line


def halvings(M: int, rtol: float) -> str:
    """The run, its steps halved 1-3 times: how the differences fall, and the h/2 run's estimate (docstring)."""
    scene = bumps(M, rtol)
    runs = [nl.simulate(scene)]
    integ = scene.compose().integrator
    R = 2.0**-integ.order
    t = runs[0].t[_times(runs[0])][-1:]
    fixed = replaying(scene, runs[0])
    times, walls = runs[0].t_all, [runs[0].wall_time]
    for _ in range(3):
        times = fine_times(times)
        runs.append(nl.simulate(fixed, integrator=replay(integ, times)))
        walls.append(runs[-1].wall_time)
    S = [_states(r, t) for r in runs]
    d = [float(_distances(S[i], S[i + 1])[0]) for i in range(3)]
    h8 = [float(_distances(S[i], S[3])[0]) for i in range(2)]
    return (f"M = {M}, rtol = {rtol:g}: {runs[0].nsteps} steps, walls {', '.join(f'{w:.1f}' for w in walls)} s; "
            f"d(h/2,h/4)/d(h,h/2) = {d[1] / d[0]:.3f}, d(h/4,h/8)/d(h/2,h/4) = {d[2] / d[1]:.3f} (2^-p = {R:g}); "
            f"h: estimate {d[0] / (1 - R):.3g}, from h/8 {h8[0]:.3g}; "
            f"h/2: estimate {d[0] / (1 / R - 1):.3g}, from h/8 {h8[1]:.3g}")


class _Recording(BogackiShampine23):
    """rk23 that keeps the largest point move of each accepted step's error estimate h Σ E_i k_i."""

    def __init__(self, *args, **kwargs):
        self.tries = {}
        super().__init__(*args, **kwargs)

    def _error_norm(self, e, y, y_new):
        e = np.array(e, dtype=float)
        e[[0, -1], 0] = 0.0  # as the norm does: the ends slide along the axis
        self.tries[self.t] = float(np.linalg.norm(e, axis=1).max())  # the last try from t is the accepted one
        return super()._error_norm(e, y, y_new)


def local_errors(M: int, rtol: float) -> str:
    """The pair's local error estimates summed, against the true time error (docstring)."""
    scene = bumps(M, rtol)
    seen = []  # the run's integrator, handed to the callback after every step
    res = nl.simulate(scene, integrator=_Recording, callback=seen.append)
    K = _times(res)
    t = res.t[K]
    true = _distances(_states(reference(scene, res), t), [res.boundary_at(k) for k in K])
    tries = seen[-1].tries
    starts = np.array(sorted(tries))
    sums = np.cumsum([tries[x] for x in starts])
    summed = np.array([sums[i - 1] if i > 0 else 0.0 for i in np.searchsorted(starts, t, side="left")])
    ratios = ", ".join(f"{r:.2f}" for r in summed / true)
    return (f"M = {M}, rtol = {rtol:g}: {res.nsteps} steps; summed local errors / true time error at "
            f"t = {', '.join(f'{x:.3g}' for x in t)}: {ratios} (true at the end {true[-1]:.3g})")


def loosened(M: int, rtol: float) -> str:
    """The same run at rtol × 8 and × 64 as time companions, against the true time error (docstring)."""
    scene = bumps(M, rtol)
    res = nl.simulate(scene)
    K = _times(res)
    t = res.t[K]
    main = [res.boundary_at(k) for k in K]
    fixed = replaying(scene, res)
    looser = [nl.simulate(fixed.with_values({"numerics.rtol": rtol * f, "numerics.atol": rtol * f / 100}))
              for f in (LOOSER, LOOSER**2)]
    true = _distances(_states(reference(scene, res), t), main)
    at8 = _states(looser[0], t)
    d1 = _distances(at8, main)
    d2 = _distances(_states(looser[1], t), at8)
    known = true > 0  # where the looser run has not yet left the run's steps, its estimate is 0
    with np.errstate(divide="ignore", invalid="ignore"):
        fixed_r = d1 / (LOOSER ** (2 / 3) - 1) / true
        fitted = np.where(d1 > 0, d1 / (np.clip(d2 / d1, 1.5, 2 * LOOSER) - 1), 0.0) / true

    def span(a):
        a = a[known]
        return f"{a.min():.2f}–{a.max():.2f}"

    return (f"M = {M}, rtol = {rtol:g}: {res.nsteps} steps in {res.wall_time:.1f} s; ×8: {looser[0].nsteps} steps "
            f"in {looser[0].wall_time:.1f} s, ×64: {looser[1].nsteps} in {looser[1].wall_time:.1f} s; at "
            f"{known.sum()} times, estimate / true time error with r = 2/3: {span(fixed_r)}, with r fitted: "
            f"{span(fitted)} (at the end {fixed_r[-1]:.2f}, {fitted[-1]:.2f}; true {true[-1]:.3g})")


#: The runs of each mode (None: the cheaper companions against the halved steps).
MODES = {None: (measure, RUNS), "halvings": (halvings, HALVINGS), "local": (local_errors, LOCAL),
         "loosened": (loosened, LOOSENED)}


def main(argv=None):
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--halvings", dest="mode", action="store_const", const="halvings",
                      help="the halved-step run as the result (docstring)")
    mode.add_argument("--local", dest="mode", action="store_const", const="local",
                      help="the pair's local error estimates summed (docstring)")
    mode.add_argument("--loosened", dest="mode", action="store_const", const="loosened",
                      help="the same run at looser rtol (docstring)")
    args = parser.parse_args(argv)
    how, runs = MODES[args.mode]
    for M, rtol in runs:
        print(how(M, rtol), flush=True)


if __name__ == "__main__":
    main()
