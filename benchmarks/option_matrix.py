"""How the numerics options compose: every combination run briefly and its outcome classified.

For each combination of the numerics options in ``AXES`` (the default matrix:
3 element/order choices × curved × curvature × kappa_at × 3 integrators ×
surface_tension × remesh × redistribute = 576 combinations) and each case, one short
run of :func:`ngslimb.simulate`:

* ``semicircle``: the expanding semicircle, ``shape.M = 16``, 5 steps
  (``numerics.dt = 5e-3``, ``numerics.t_end = 0.025``);
* ``three-bumps``: the paper's non-convex bud (its default M = 48), 20 steps
  (``numerics.dt = 1e-4``, ``numerics.t_end = 2e-3``).

Each outcome is one of

* ``refused``: a :class:`ngslimb.errors.ParameterError` before the run starts, from
  ``Scene.with_values`` (column ``where = scene``) or raised by ``simulate``
  (``where = simulate``): the combination is declared invalid;
* ``failed``: ``res.status == "failed"``, a failure during the run (``message``);
* ``finished``: ``res.status == "finished"``;
* ``crashed``: any other exception, an unexpected status, or no result within
  ``--timeout`` seconds: a bug (``message`` is ``Type: text``).

For a finished semicircle run the error against the exact solution is recorded:
``max_i | |A_i| - R(t) |`` with ``R(t) = R0 exp(S t / 2)``, R0 = 1, S = 2 and
``t = res.t_all[-1]``. Every run records its wall time (set-up included) and
``res.nsteps``.

Output: a CSV with one row per combination and case (the axis values, ``case``,
``outcome``, ``where``, ``message``, ``error``, ``wall_s``, ``steps``), written as
the runs go, and a summary on stdout: per case the outcome counts, the distinct
refusal messages (first line) with counts, the distinct mid-run failure reasons
with counts (the "step n, from t = ...:" prefix dropped and numbers shown as ``#``,
with one full example), the crashes, per-axis breakdowns of the outcomes, and for the
semicircle the max and median error of the finished runs and the worst 5 finished
combinations. Progress goes to stderr, one line per run. Ctrl-C stops after the
current run and prints the summary of what ran.

Only the public API is used (``scenes.load``, ``Scene.with_values``, ``simulate``,
``Result.status / message / final_boundary / t_all / nsteps``,
``errors.ParameterError``), so the script runs unchanged on later versions that
keep it; ``--integrators`` puts new integrators on the matrix.

Run::

    python benchmarks/option_matrix.py [--case semicircle|three-bumps|both] [--pairwise]
        [--integrators euler,rk4,rk23] [--csv option_matrix.csv] [--timeout 300]

``--pairwise`` runs a greedy pairwise covering array of the matrix instead (every pair
of values of any two axes at least once; 10 combinations for the default axes; a pair
that only occurs in refused combinations is then never actually run).
On a 2-core machine with one BLAS thread (set ``OPENBLAS_NUM_THREADS=1``), with
another job running, the full default matrix (1152 runs) takes about 6 minutes for both
cases (under 1 minute of it the semicircle's); ``--pairwise`` about 15 s. A refused
combination shows the message of the first check it fails.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import csv
import itertools
import logging
import math
import re
import signal
import sys
import time
import warnings
from collections import Counter

import numpy as np

import ngslimb as nl
from ngslimb.errors import ParameterError

# -- the matrix ------------------------------------------------------------------------
# Each axis: (name, [(label, {scene key: value, ...}), ...]). A combination takes one
# value of every axis and merges their dicts into one with_values call.


def _simple(key: str, values) -> tuple[str, list]:
    """An axis over one numerics key; the labels are the values as TOML spells them."""
    def label(v):
        return str(v).lower() if isinstance(v, bool) else str(v)
    return key, [(label(v), {f"numerics.{key}": v}) for v in values]


AXES = [
    ("element", [
        ("mini", {"numerics.element": "mini"}),
        ("taylor-hood-2", {"numerics.element": "taylor-hood", "numerics.order": 2}),
        ("taylor-hood-3", {"numerics.element": "taylor-hood", "numerics.order": 3}),
    ]),
    _simple("curved", [False, True]),
    _simple("curvature", ["spline", "quintic"]),
    _simple("kappa_at", ["nodes", "quadrature"]),
    _simple("integrator", ["euler", "rk4", "rk23"]),
    _simple("surface_tension", ["explicit", "semi-implicit"]),
    _simple("remesh", ["every-step", "when-needed"]),
    _simple("redistribute", ["none", "arclength"]),
]

# The cases: built-in scene and the values that make each run short.
CASES = {
    "semicircle": ("semicircle", {"shape.M": 16, "numerics.dt": 5e-3, "numerics.t_end": 0.025}),
    "three-bumps": ("three-bumps", {"numerics.dt": 1e-4, "numerics.t_end": 2e-3}),
}

# The semicircle's exact solution R(t) = R0 exp(S t / 2) (the scene's R0 and S).
R0, S = 1.0, 2.0

OUTCOMES = ("refused", "failed", "finished", "crashed")


# -- combinations ----------------------------------------------------------------------
def full_product(axes) -> list[tuple[int, ...]]:
    """Every combination, as tuples of value indices (one per axis)."""
    return list(itertools.product(*(range(len(values)) for _, values in axes)))


def pairwise(axes) -> list[tuple[int, ...]]:
    """A pairwise covering array: every pair of values of any two axes in some row.

    Greedy: of all combinations, repeatedly take the one covering the most pairs
    not yet covered (the first in product order on a tie), until none is left.
    """
    sizes = [len(values) for _, values in axes]
    pairs_of = lambda c: {(a, c[a], b, c[b]) for a, b in itertools.combinations(range(len(c)), 2)}  # noqa: E731
    uncovered = {(a, i, b, j) for a, b in itertools.combinations(range(len(sizes)), 2)
                 for i in range(sizes[a]) for j in range(sizes[b])}
    candidates = full_product(axes)
    rows = []
    while uncovered:
        best = max(candidates, key=lambda c: len(pairs_of(c) & uncovered))
        rows.append(best)
        uncovered -= pairs_of(best)
    return rows


def combination_values(axes, combo) -> tuple[dict, dict]:
    """(labels by axis name, merged scene values) of a combination."""
    labels, values = {}, {}
    for (name, choices), k in zip(axes, combo, strict=True):
        label, vals = choices[k]
        labels[name] = label
        values.update(vals)
    return labels, values


# -- one run ---------------------------------------------------------------------------
class RunTimeout(BaseException):
    """No result within --timeout seconds (a BaseException, so simulate does not swallow it)."""


class _Flags:
    interrupted = False
    timed_out = False


def _on_sigint(signum, frame):
    _Flags.interrupted = True
    raise KeyboardInterrupt


def _on_alarm(signum, frame):
    _Flags.timed_out = True
    raise RunTimeout


def first_line(text) -> str:
    lines = str(text).strip().splitlines()
    return lines[0] if lines else ""


def one_line(text) -> str:
    return " | ".join(line.strip() for line in str(text).strip().splitlines())


def radial_error(res) -> float:
    """max_i | |A_i| - R0 exp(S t / 2) | at the last time reached."""
    pts = np.asarray(res.final_boundary, dtype=float)
    t = float(res.t_all[-1])
    return float(np.max(np.abs(np.hypot(pts[:, 0], pts[:, 1]) - R0 * math.exp(S * t / 2))))


def run_one(case: str, values: dict, timeout: float) -> dict:
    """Run one combination of one case; the outcome fields of its CSV row."""
    scene_name, base = CASES[case]
    row = {"outcome": "", "where": "", "message": "", "error": "", "wall_s": "", "steps": ""}
    _Flags.timed_out = False
    t0 = time.perf_counter()
    if timeout > 0 and hasattr(signal, "setitimer"):
        signal.setitimer(signal.ITIMER_REAL, timeout)
    stage = "scene"
    try:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = nl.scenes.load(scene_name).with_values({**base, **values})
                stage = "simulate"
                res = nl.simulate(scene)
        finally:
            if hasattr(signal, "setitimer"):
                signal.setitimer(signal.ITIMER_REAL, 0)
    except ParameterError as exc:
        row.update(outcome="refused", where=stage, message=one_line(exc))
    except RunTimeout:
        row.update(outcome="crashed", where=stage, message=f"RunTimeout: no result within {timeout:g} s")
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a bug
        row.update(outcome="crashed", where=stage, message=one_line(f"{type(exc).__name__}: {exc}"))
    else:
        row["where"] = "simulate"
        row["steps"] = res.nsteps
        if _Flags.interrupted:  # simulate caught our Ctrl-C and returned
            raise KeyboardInterrupt
        if _Flags.timed_out:  # simulate caught the timeout and returned
            row.update(outcome="crashed", message=f"RunTimeout: no result within {timeout:g} s ({res.message})")
        elif res.status == "finished":
            row.update(outcome="finished", message=one_line(res.message))
            if case == "semicircle":
                try:
                    row["error"] = radial_error(res)
                except Exception as exc:  # noqa: BLE001 - a result without a usable boundary is a bug
                    row.update(outcome="crashed",
                               message=one_line(f"{type(exc).__name__} reading the result: {exc}"))
        elif res.status == "failed":
            row.update(outcome="failed", message=one_line(res.message))
        else:
            row.update(outcome="crashed", message=one_line(f"unexpected status {res.status!r}: {res.message}"))
    row["wall_s"] = time.perf_counter() - t0
    return row


# -- summary ---------------------------------------------------------------------------
_PREFIX = re.compile(r"^\s*step \d+,\s*(from\s+)?t = [^:]*:\s*")
_NUMBER = re.compile(r"(?<![\w.])[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def failure_reason(message: str) -> str:
    """A failure message without its step/time prefix, numbers as '#': the grouping key."""
    return _NUMBER.sub("#", _PREFIX.sub("", first_line(message)))


def _fmt(x, spec=".3e") -> str:
    return format(x, spec) if isinstance(x, float) else str(x)


def summarize(rows: list[dict], axes, cases, out=sys.stdout, elapsed: float | None = None, total=None) -> None:
    """Print the summary tables of the runs in `rows`."""
    p = lambda *a: print(*a, file=out)  # noqa: E731
    names = [name for name, _ in axes]
    p(f"# ngslimb option matrix: {nl.__file__}")
    p("axes: " + "; ".join(f"{name} = {{{', '.join(label for label, _ in ch)}}}" for name, ch in axes))
    if total is not None:
        p(f"runs: {len(rows)} of {total}" + ("" if len(rows) == total else " (interrupted: partial summary)"))
    if elapsed is not None:
        p(f"wall time: {elapsed:.1f} s ({elapsed / 60:.1f} min)")
    for case in cases:
        rs = [r for r in rows if r["case"] == case]
        if not rs:
            continue
        p("")
        p(f"## {case}: {len(rs)} combinations")
        counts = Counter(r["outcome"] for r in rs)
        p("")
        p("| " + " | ".join(OUTCOMES) + " | total | wall s (all runs) |")
        p("|" + "---|" * (len(OUTCOMES) + 2))
        p("| " + " | ".join(str(counts.get(o, 0)) for o in OUTCOMES)
          + f" | {len(rs)} | {sum(r['wall_s'] for r in rs):.1f} |")

        fin = [r for r in rs if r["outcome"] == "finished"]
        if fin:
            w = np.array([r["wall_s"] for r in fin])
            p(f"\nfinished runs: wall s per run median {np.median(w):.3f}, max {w.max():.3f}; "
              f"steps median {np.median([r['steps'] for r in fin]):g}")

        def grouped(title, outcome, key, example=False, rs=rs):
            sel = [r for r in rs if r["outcome"] == outcome]
            if not sel:
                return
            groups = Counter(key(r) for r in sel)
            first = {}
            for r in sel:
                first.setdefault(key(r), first_line(r["message"]))
            p(f"\n### {title} ({len(sel)})\n")
            p("| count | message |" + (" example |" if example else ""))
            p("|---|---|" + ("---|" if example else ""))
            for msg, n in groups.most_common():
                p(f"| {n} | {msg} |" + (f" {first[msg]} |" if example else ""))

        grouped("refusal messages", "refused", lambda r: first_line(r["message"]))
        grouped("mid-run failure reasons", "failed", lambda r: failure_reason(r["message"]), example=True)
        grouped("crashes", "crashed", lambda r: first_line(r["message"]))

        p("\n### per axis value\n")
        semi = case == "semicircle"
        p("| axis | value | runs | " + " | ".join(OUTCOMES) + " |" + (" max error |" if semi else ""))
        p("|---|---|---|" + "---|" * len(OUTCOMES) + ("---|" if semi else ""))
        for name, choices in axes:
            for label, _ in choices:
                sel = [r for r in rs if r[name] == label]
                c = Counter(r["outcome"] for r in sel)
                line = f"| {name} | {label} | {len(sel)} | " + " | ".join(str(c.get(o, 0)) for o in OUTCOMES) + " |"
                if semi:
                    errs = [r["error"] for r in sel if isinstance(r["error"], float)]
                    line += f" {max(errs):.3e} |" if errs else " |"
                p(line)

        if semi:
            errs = [r for r in fin if isinstance(r["error"], float)]
            if errs:
                e = np.array([r["error"] for r in errs])
                p(f"\n### semicircle error max_i ||A_i| - R(t)| of the {len(errs)} finished runs\n")
                p(f"max {e.max():.3e}, median {np.median(e):.3e}, min {e.min():.3e}")
                p("\nworst 5 finished:\n")
                p("| error | " + " | ".join(names) + " | wall s | steps |")
                p("|---|" + "---|" * len(names) + "---|---|")
                for r in sorted(errs, key=lambda r: -r["error"])[:5]:
                    p(f"| {r['error']:.3e} | " + " | ".join(r[n] for n in names)
                      + f" | {r['wall_s']:.3f} | {r['steps']} |")


# -- main ------------------------------------------------------------------------------
def build_axes(integrators: str | None):
    axes = list(AXES)
    if integrators:
        names = [s.strip() for s in integrators.split(",") if s.strip()]
        axes = [_simple("integrator", names) if name == "integrator" else (name, ch) for name, ch in axes]
    return axes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", choices=["semicircle", "three-bumps", "both"], default="both")
    ap.add_argument("--pairwise", action="store_true", help="a pairwise covering array instead of the full product")
    ap.add_argument("--integrators", help="comma-separated values of the integrator axis (default euler,rk4,rk23)")
    ap.add_argument("--csv", default="option_matrix.csv", help="CSV to write (default: %(default)s)")
    ap.add_argument("--timeout", type=float, default=300.0,
                    help="seconds before a run counts as hung (crashed); 0: no limit (default: %(default)s)")
    args = ap.parse_args(argv)

    logging.getLogger("ngslimb").addHandler(logging.NullHandler())  # no log lines from failed runs
    axes = build_axes(args.integrators)
    combos = pairwise(axes) if args.pairwise else full_product(axes)
    cases = ["semicircle", "three-bumps"] if args.case == "both" else [args.case]
    names = [name for name, _ in axes]
    fields = names + ["case", "outcome", "where", "message", "error", "wall_s", "steps"]
    total = len(combos) * len(cases)
    print(f"{len(combos)} combinations x {len(cases)} case(s) = {total} runs; CSV {args.csv}", file=sys.stderr)

    old_int = signal.signal(signal.SIGINT, _on_sigint)
    if hasattr(signal, "SIGALRM"):
        signal.signal(signal.SIGALRM, _on_alarm)
    rows = []
    interrupted = False
    t_start = time.perf_counter()
    try:
        # Warm-up (imports, first mesh), not recorded, so the first timed run is not special.
        try:
            run_one(cases[0], {}, args.timeout)
        except KeyboardInterrupt:
            raise
        except BaseException:  # noqa: BLE001
            pass
        t_start = time.perf_counter()
        with open(args.csv, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=fields)
            writer.writeheader()
            k = 0
            for case in cases:
                for combo in combos:
                    labels, values = combination_values(axes, combo)
                    row = {**labels, "case": case, **run_one(case, values, args.timeout)}
                    rows.append(row)
                    writer.writerow({f: (_fmt(row[f], ".6e") if f == "error" else
                                         _fmt(row[f], ".4f") if f == "wall_s" else row[f]) for f in fields})
                    fh.flush()
                    k += 1
                    extra = f" err {row['error']:.2e}" if isinstance(row["error"], float) else ""
                    note = "" if row["outcome"] == "finished" else f": {first_line(row['message'])[:100]}"
                    print(f"[{k}/{total}] {case} {' '.join(labels.values())} -> {row['outcome']} "
                          f"{row['wall_s']:.2f} s{extra}{note}", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        interrupted = True
        print("\ninterrupted: summary of the runs so far", file=sys.stderr)
    finally:
        signal.signal(signal.SIGINT, old_int)
    summarize(rows, axes, cases, elapsed=time.perf_counter() - t_start, total=total)
    return 130 if interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
