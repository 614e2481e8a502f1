"""Largest stable time step of every integrator against h and γ (SPEC §4.3, §5).

The motion (12), dA_i/dt = (v_h(A_i)·ν_i) ν_i, with surface tension p = γκ (9) is a
stiff ODE in the points A0…AM: a grid-scale wave of Γ1 relaxes at a rate ∝ γ/(μh), so
an explicit integrator is stable only for Δt below a limit ∝ μh/γ (SPEC §4.3: first
order in h, not the Δt ∝ h³ of Hele-Shaw). This example measures that limit.

**Case.** The perturbed semicircle r(θ) = R0 (1 + ε cos(k (θ + π/2))), R0 = 1, ε = 0.02,
k = 8 (``shapes.perturbed_semicircle``), M equal-angle chords, h = π/M; μ = 1, f = 0 and
S = 0: the shape only relaxes towards the half disc of the same area. S = 0 isolates
the capillary relaxation, which is what sets the limit (the grid modes decay at
≈ γ/(μh) ≫ S = 2 of the paper's runs), and leaves a single time scale μR0/γ: the
discrete problem depends on γ and Δt only through γΔt/μ, so the γ rows must give
Δt_max ∝ 1/γ exactly (slope −1 to the bisection resolution) — a check that every
scheme, the semi-implicit one included, scales as it should. MINI element, n_axis =
max(2, round(2M/π)) edges on Γ2 (Γ2 edges as long as the chords), and an interior mesh
graded from the boundary up to maxh = 0.25 instead of the default uniform mesh of size
h: the limit is set by the boundary-scale modes, which decay within ~h of Γ1, and the
uniform mesh at M = 256 has 12 000 vertices and costs ~1.8 s a solve (graded: 1 600
vertices, ~0.3 s). The full run checks this choice at M = 64, where the Euler limit on
the uniform mesh is measured as well ("mesh check").

**Criterion.** A run of N = 20 steps of size Δt (T = 20 Δt) is stable if it reaches T
(no self-intersection, no point across the axis, no pinch-off) and the grid-scale
roughness ρ = max_i |r_{i+1} − 2 r_i + r_{i−1}| of the radius r_i = |A_i| is, at the
end, neither above its initial value nor growing over the last 5 steps:
ρ_N ≤ ρ_0 and (ρ_N ≤ ρ_{N−5} or ρ_N ≤ 10⁻³ ρ_0; below that floor the shape has relaxed
and ρ only wanders at its round-off level, ~4e-8 at M = 64). The second condition catches the runs just above
the limit, in
which the decaying k = 8 wave hides the growing saw-tooth for ~10 steps.

**Search.** Per cell (M, γ, integrator): a guess Δt_g (from the cells already done:
the h-scaling fitted so far for Euler, the ratio to Euler measured at the previous M
for the other schemes; for the first cell Δt = 1.5 μh/γ), a bracket [stable, unstable]
by steps of ×1.4 or ÷1.4 from it, then 2 bisections in log Δt (1 at M = 256), so the
bracket closes to a ratio 1.4^(1/4) ≈ 1.09 (1.18); about 4 runs per cell. Reported:
the largest Δt found stable and the smallest found unstable; the fits use their
geometric mean. Forward Euler with Bänsch's semi-implicit surface tension is run
first at a cap of 100 × the explicit Euler limit of its row; "≥ cap" means it was
stable there (otherwise it is bracketed downwards by halving). A cell's guess reads
only the cells before it in the tables' order that it depends on (its own column at
the smaller M, Euler at its M), so the searches of cells that do not depend on each
other run at once: with ``--workers N`` their trials (and the adaptive runs) go to N
Dask processes (the sweep engine, ``ngslimb.studies.engines``), with the same brackets.

The linear theory for a spectrum on the negative real axis predicts the explicit
schemes' limits in the ratio of their real stability intervals: Euler 2, Heun 2,
SSPRK3 2.51, RK4 2.79 (and the adaptive pairs' propagating schemes: rk23 2.51, rk45
3.31); the tables print the measured ratios next to them.

**Adaptive pairs.** rk23 and rk45 with the default rtol = 1e-5, atol = 1e-7 and a first
try Δt = 1 (far beyond stability) at M = 64 and 128 to T = 1.5 (20 and 40 Euler
limits): mean accepted step (against the Euler limit of the table), Stokes solves,
rejections, the decay of the wave (max_i |r_i − mean r|) and the grid-scale roughness
ρ at the end and at its worst. The controller sits at the stability boundary, which
keeps a saw-tooth bounded at the tolerance level (~2 rtol in r, independent of h);
rk23 at rtol = 1e-5 shows it shrink with the tolerance at about the same cost.

What to look at (full run, 2 cores shared with another job): every explicit limit
follows the law, Δt_max ≈ C μh/γ with fitted slopes 0.93 (Euler), 0.94 (Heun), 0.94
(SSPRK3), 0.98 (RK4) in h and −1.00 ± 0.01 in γ; C ≈ 1.55 for Euler (1.43 at M = 32,
1.63 at M = 256) and the ratios to Euler, 1.01 / 1.27 / 1.44, are the linear theory's
1 / 1.26 / 1.39. The uniform mesh gives the same Euler limit at M = 64 (ratio 1.04,
within the bracket). Semi-implicit Euler is stable at the cap, 100 × the explicit limit,
at every M and γ (target ≥ 20×: met), and keeps the area to 1.5e-4 in 20 steps there.
rk23 and rk45 from Δt = 1 never fail: they settle at 1.2–1.4 and 1.56 × the Euler
limit (theory 1.26 and 1.65), with 3–5 rejections in all, and the wave decays (×0.01).
Their saw-tooth stays bounded (ρ at most 2.2 × its start, at the end 0.1–1 × it,
depending on where the run stops; the RMS of the second difference ends at 0.02–0.13
× its start); at rtol = 1e-5 rk23 ends at ρ = 0.04 × its start for 3 % more solves.

Prints markdown tables; writes ``stability.csv`` (one row per cell),
``stability_runs.csv`` (every run), ``stability_adaptive.csv`` and ``stability.png``
(log–log Δt_max against h and against γ) into ``--out`` (default ``out/stability``).

Run::

    python examples/stability.py [--quick] [--out DIR] [--workers N]

About 6 minutes on 2 cores one run after another (375 s measured: 102 trial runs, 5233
Stokes solves, 45 s of it in the adaptive runs), 3.7 minutes with ``--workers 2`` (219 s);
``--quick`` (Euler and semi-implicit Euler, M = 16, 32, 64 — three levels for the slope in h,
the largest with one bisection — γ = 1, no adaptive runs) about 6 s.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before NGSolve loads OpenBLAS

import argparse
import logging
import math
import time
from pathlib import Path

import numpy as np

import ngslimb as nl
from ngslimb.output.tables import write_csv
from ngslimb.studies.stability import (
    DEPTH,
    EPS,
    FLOOR,
    K_LAST,
    MAXH,
    MODE,
    MU,
    N_STEPS,
    R0,
    SEMI,
    S,
    make_scene,
    roughness,
    roughness_rms,
    wave,
)
from ngslimb.verify.convergence import fitted_order, fitted_order_or_nan, markdown_table

# The case (perturbed semicircle, S = 0), the measures, the criterion and the search.

# Parameters (the case's and the criterion's are in ngslimb.studies.stability)
BRACKET_SEMI = 2.0  # downward from the cap, where no guess is known
DEPTH_LAST = 1  # bisections per cell for the largest M (DEPTH for the others)
SEMI_CAP = 100.0  # semi-implicit Euler is tried at SEMI_CAP × the explicit Euler limit
SEMI_TARGET = 20.0  # the target: stable at ≥ 20 × the explicit limit at the same M
C_GUESS = 1.5  # first guess Δt = C μh/γ (measured: Euler's limit ≈ 1.55 μh/γ at M = 64)
EXPLICIT = ("euler", "heun", "ssprk3", "rk4")
COLUMNS = EXPLICIT + (SEMI,)
MS, MS_QUICK = (32, 64, 128, 256), (16, 32, 64)
GAMMAS, GAMMAS_QUICK = (0.1, 1.0, 10.0), (1.0,)
M_GAMMA = 64  # the γ rows are at this M
# Real stability interval |z| of each scheme's stability polynomial (z = −Δt λ).
REAL_INTERVAL = {"euler": 2.0, "heun": 2.0, "ssprk3": 2.5127, "rk4": 2.7853, "rk23": 2.5127, "rk45": 3.3066}
ADAPTIVE = (("rk23", 1e-5, 1e-7), ("rk45", 1e-5, 1e-7))  # the defaults
ADAPTIVE_EXTRA = (("rk23", 1e-4, 1e-6),)  # the former default, at the largest adaptive M only
ADAPTIVE_MS, ADAPTIVE_T, ADAPTIVE_DT0 = (64, 128), 1.5, 1.0

CELL_FIELDS = ["table", "M", "h", "gamma", "integrator", "dt_stable", "dt_unstable", "dt_max", "capped", "runs",
               "solves", "wall_s"]
RUN_FIELDS = ["M", "h", "gamma", "integrator", "maxh", "dt", "T", "status", "nsteps", "nsolves", "rho0", "rho_end",
              "rho_before", "wave0", "wave_end", "area_change", "stable", "wall_s", "message"]
ADAPTIVE_FIELDS = ["M", "h", "integrator", "rtol", "atol", "dt_first", "T", "status", "nsteps", "nrejected",
                   "nsolves", "mean_dt", "min_dt", "max_dt", "euler_limit", "mean_dt_over_euler", "wave0",
                   "wave_end", "wave_decay", "rho0", "rho_end", "rho_max", "rho_rms0", "rho_rms_end", "wall_s",
                   "message"]


# The search over cells
def _mid(cell) -> float:
    """The estimate of the limit: geometric mean of the bracket (the stable end if open)."""
    lo, hi = cell["dt_stable"], cell["dt_unstable"]
    if lo is None:
        return hi
    return lo if hi is None else math.sqrt(lo * hi)


def _cell_specs(Ms, gammas, columns, mesh_check):
    """The cells in the tables' order: (key, table, M, γ, column, maxh, last, copy) each; a γ = 1 cell of
    the γ table is a copy of the M table's (copy = True), the mesh check is not stored as a result."""
    specs, keys = [], set()
    for M in Ms:
        for column in columns:
            specs.append(((M, 1.0, column), "M", M, 1.0, column, MAXH, M == max(Ms) and len(Ms) > 2, False))
            keys.add((M, 1.0, column))
    for gamma in gammas:
        for column in columns:
            key = (M_GAMMA, gamma, column)
            specs.append((key, "gamma", M_GAMMA, gamma, column, MAXH, False, key in keys))
            keys.add(key)
    if mesh_check:
        specs.append((None, "mesh check (uniform mesh of size h)", M_GAMMA, 1.0, "euler", "auto", False, False))
    return specs


def _needs(specs, i):
    """What the guess of cell i reads: the cells before it in the tables' order that it depends on
    (so that, run in any order, each cell gets the guess it gets in that order)."""
    key, _, M, gamma, column, _, _, copy = specs[i]
    before = [s[0] for s in specs[:i] if s[0] is not None and not s[7]]
    if column == SEMI:
        return {(M, gamma, "euler")}
    if column == "euler":
        if gamma != 1.0 and (M, 1.0, "euler") in before:
            return {(M, 1.0, "euler")}
        return {k for k in before if k[2] == "euler" and k[1] == gamma}
    same = {k for k in before if k[2] == column}
    return {(M, gamma, "euler")} | same | {(m, g, "euler") for m, g, _ in same}


def stability_cells(Ms, gammas, columns, *, depth=DEPTH, depth_last=DEPTH_LAST, mesh_check=False, verbose=True,
                    workers=0, engine=None):
    """Every (M, γ = 1) and (M_GAMMA, γ) cell; the run records.

    Each cell is a search (``stability.search_steps``); the trials of all cells whose
    guesses are known run at once on the sweep engine (``workers`` Dask processes, or
    here one after another for 0). A cell's guess depends only on the cells before it in
    the tables' order that it reads (``_needs``), so the brackets are the same with any
    number of workers (or any `engine` of ``ngslimb.studies.engines``, which is then left open).
    """
    from collections import deque

    from ngslimb.studies.engines import make_engine
    from ngslimb.studies.stability import search_steps, trial_job

    specs = _cell_specs(Ms, gammas, columns, mesh_check)
    done = {}  # key -> cell, filled as cells finish
    order = [s[0] for s in specs if s[0] is not None and not s[7]]
    result = [None] * len(specs)
    searches, started, queue = {}, set(), deque()
    n_trials = [0]

    def guess_for(i):
        # The serial rule, reading only the cells before i (all finished: they are its needs).
        key, _, M, gamma, column, _, _, _ = specs[i]
        view = {k: done[k] for k in order[:sum(1 for s in specs[:i] if s[0] is not None and not s[7])] if k in done}
        h = math.pi / M
        if column == "euler":
            if gamma != 1.0 and (M, 1.0, "euler") in view:  # the law's 1/γ from the γ = 1 cell
                return _mid(view[M, 1.0, "euler"]) / gamma
            prev = sorted((m, _mid(c)) for (m, g, col), c in view.items() if col == "euler" and g == gamma)
            if len(prev) >= 2:
                p = fitted_order([math.pi / m for m, _ in prev[-2:]], [d for _, d in prev[-2:]])
                return prev[-1][1] * (h / (math.pi / prev[-1][0])) ** p
            if prev:
                return prev[-1][1] * h / (math.pi / prev[-1][0])
            return C_GUESS * MU * h / gamma
        ratios = [_mid(c) / _mid(view[m, g, "euler"]) for (m, g, col), c in view.items() if col == column]
        ratio = ratios[-1] if ratios else REAL_INTERVAL[column] / 2
        return ratio * _mid(done[M, gamma, "euler"])

    def submit(i, dt):
        key, _, M, gamma, column, maxh, _, _ = specs[i]
        n_trials[0] += 1
        queue.append({"id": f"c{i}-t{n_trials[0]}", "values": {}, "cell": i,
                      "args": {"M": M, "gamma": gamma, "column": column, "dt": dt, "maxh": maxh}})

    def start(i):
        key, _, M, gamma, column, _, last, _ = specs[i]
        started.add(i)
        if column == SEMI:
            cap = SEMI_CAP * done[M, gamma, "euler"]["dt_stable"]
            gen = search_steps(cap, factor=BRACKET_SEMI, depth=depth_last if last else depth, cap=cap)
        else:
            gen = search_steps(guess_for(i), depth=depth_last if last else depth)
        searches[i] = gen
        submit(i, next(gen))

    def start_ready():
        finished = set(done)
        for i, spec in enumerate(specs):
            if i not in started and not spec[7] and _needs(specs, i) <= finished:
                start(i)

    def on_row(job, rec):
        i = job["cell"]
        if "stable" not in rec:  # the trial's worker died: counted as unstable, with the reason
            rec = {**job["args"], "h": math.pi / job["args"]["M"], "integrator": job["args"]["column"],
                   "status": "failed", "nsolves": 0, "stable": False, "wall_s": 0.0, "message": rec["message"]}
        gen = searches[i]
        try:
            submit(i, gen.send(rec))
        except StopIteration as stop:
            # The cell's own cost: its trials' wall times (cells run interleaved, on any worker).
            finish(i, stop.value, sum(r["wall_s"] for r in stop.value["runs"]))
            start_ready()

    def finish(i, cell, wall):
        key, table, M, gamma, column, _, _, _ = specs[i]
        cell.update(table=table, M=M, h=math.pi / M, gamma=gamma, integrator=column, wall_s=wall,
                    solves=sum(r["nsolves"] for r in cell["runs"]))
        cell["dt_max"] = _mid(cell)
        result[i] = cell
        if key is not None:
            done[key] = cell
        if verbose:
            seq = " ".join(f"{r['dt']:.4g}{'✓' if r['stable'] else '✗'}" for r in cell["runs"])
            print(f"  {table} M={M} γ={gamma:g} {column}: {seq} → [{_fmt(cell['dt_stable'])}, "
                  f"{_fmt(cell['dt_unstable'])}] ({len(cell['runs'])} runs, {cell['solves']} solves, "
                  f"{wall:.1f} s)", flush=True)

    own = engine is None
    engine = make_engine(workers) if own else engine
    try:
        start_ready()
        engine.run(trial_job, queue, on_row)
    finally:
        if own:
            engine.close()
    cells = [dict(done[s[0]], table="gamma") if s[7] else result[i] for i, s in enumerate(specs)]
    all_runs = [r for i, c in enumerate(cells) if not specs[i][7] for r in c["runs"]]
    return cells, all_runs


# Adaptive pairs
def adaptive_run(M: int, integrator: str = "rk23", T: float = ADAPTIVE_T, rtol: float | None = None,
                 atol: float | None = None, dt_first: float = ADAPTIVE_DT0) -> dict:
    """An adaptive pair from a first try `dt_first` to T; its steps, cost and smoothness.

    rtol, atol default to the integrator's own defaults.
    """
    from ngslimb.stepping.integrator import get_integrator

    cls = get_integrator(integrator)
    rtol = cls.rtol if rtol is None else rtol
    atol = cls.atol if atol is None else atol
    rec = {"nrejected": 0}
    res = nl.simulate(make_scene(M, 1.0, integrator, dt_first, T, rtol=rtol, atol=atol),
                      callback=lambda s: rec.update(nrejected=s.nrejected))
    steps = np.diff(res.t_all)
    b = res.boundaries
    rho = [roughness(p) for p in b]
    w0, w1 = wave(b[0]), wave(res.final_boundary)
    return {
        "M": M, "h": math.pi / M, "integrator": integrator, "rtol": rtol, "atol": atol, "dt_first": dt_first, "T": T,
        "status": res.status, "nsteps": res.nsteps, "nrejected": rec["nrejected"], "nsolves": res.nsolves,
        "mean_dt": float(steps.mean()) if len(steps) else np.nan,
        "min_dt": float(steps.min()) if len(steps) else np.nan, "max_dt": float(steps.max()) if len(steps) else np.nan,
        "steps": steps, "wave0": w0, "wave_end": w1, "wave_decay": w1 / w0, "rho0": rho[0], "rho_end": rho[-1],
        "rho_max": max(rho), "rho_rms0": roughness_rms(b[0]), "rho_rms_end": roughness_rms(res.final_boundary),
        "wall_s": res.wall_time, "message": res.message,
    }


def _adaptive_job(todo) -> dict:
    M, name, rtol, atol = todo
    return adaptive_run(M, name, ADAPTIVE_T, rtol, atol)


def _adaptive_runs(todo, workers=0) -> list:
    """:func:`adaptive_run` of each (M, integrator, rtol, atol), on the sweep engine; in `todo`'s order."""
    from ngslimb.studies.engines import map_jobs

    def show(item, a):
        M, name, rtol, _ = item
        print(f"  adaptive M={M} {name} rtol={rtol:g}: {a['status']}, {a['message']} ({a['wall_s']:.1f} s)",
              flush=True)

    return map_jobs(_adaptive_job, todo, workers, on_result=show)


# Report
def _fmt(x, cap=False) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "–"
    return f"{'≥ ' if cap else ''}{x:.3g}"


def _cell_text(c) -> str:
    if c["capped"]:
        return _fmt(c["dt_stable"], cap=True)
    return f"{_fmt(c['dt_stable'])}–{_fmt(c['dt_unstable'])}"


def _semi_ratio(cells, key):
    """(ratio, capped) of the semi-implicit to the explicit Euler limit per row key."""
    rows = {}
    for c in cells:
        rows.setdefault(c[key], {})[c["integrator"]] = c
    out = {}
    for k, r in rows.items():
        if SEMI in r and "euler" in r and r[SEMI]["dt_stable"] is not None:
            out[k] = (r[SEMI]["dt_stable"] / r["euler"]["dt_stable"], r[SEMI]["capped"])
    return out


def _table(cells, key, columns, title):
    print(f"\n### {title}\n")
    header = (["M", "h"] if key == "M" else ["γ"]) + [c if c != SEMI else "euler + semi-implicit" for c in columns]
    if SEMI in columns:
        header.append("semi / euler")
    ratios = _semi_ratio(cells, key)
    lines = []
    for k in dict.fromkeys(c[key] for c in cells):
        row = {c["integrator"]: c for c in cells if c[key] == k}
        line = [str(k), f"{math.pi / k:.4f}"] if key == "M" else [f"{k:g}"]
        line += [_cell_text(row[c]) if c in row else "" for c in columns]
        if SEMI in columns:
            ratio, capped = ratios.get(k, (np.nan, False))
            line.append(f"{'≥ ' if capped else ''}{ratio:.0f}")
        lines.append(line)
    print(markdown_table(header, lines))


def _fits(cells, columns):
    """Fitted slope in h (γ = 1) and in γ (M = M_GAMMA) per explicit integrator; ratios to Euler."""
    out = {}
    for col in columns:
        if col == SEMI:
            continue
        hm = [(c["h"], c["dt_max"]) for c in cells if c["table"] == "M" and c["integrator"] == col
              and c["dt_max"] is not None]
        gm = [(c["gamma"], c["dt_max"]) for c in cells if c["table"] == "gamma" and c["integrator"] == col
              and c["dt_max"] is not None]
        eu = {c["M"]: c["dt_max"] for c in cells if c["table"] == "M" and c["integrator"] == "euler"}
        ratio = [c["dt_max"] / eu[c["M"]] for c in cells if c["table"] == "M" and c["integrator"] == col
                 and c["dt_max"] is not None and eu.get(c["M"])]
        const = [c["dt_max"] / (MU * c["h"]) for c in cells if c["table"] == "M" and c["integrator"] == col
                 and c["dt_max"] is not None]
        out[col] = {
            "slope_h": fitted_order_or_nan([h for h, _ in hm], [d for _, d in hm]),
            "slope_gamma": fitted_order_or_nan([g for g, _ in gm], [d for _, d in gm]),
            "ratio_to_euler": float(np.mean(ratio)) if ratio else np.nan,
            "ratio_theory": REAL_INTERVAL[col] / 2,
            "C": float(np.mean(const)) if const else np.nan,
        }
    return out


def _plot(cells, columns, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    markers = dict(zip(COLUMNS, "osDv^", strict=False))  # ^: the semi-implicit points are lower bounds
    for ax, key, table in ((axes[0], "h", "M"), (axes[1], "gamma", "gamma")):
        for col in columns:
            cs = sorted((c for c in cells if c["table"] == table and c["integrator"] == col), key=lambda c: c[key])
            cs = [c for c in cs if c["dt_stable"] is not None]
            if not cs:
                continue
            x = np.array([c[key] for c in cs])
            y = np.array([c["dt_max"] for c in cs])
            lo = y - np.array([c["dt_stable"] for c in cs])
            hi = np.array([(c["dt_unstable"] or c["dt_max"]) for c in cs]) - y
            name = "euler + semi-implicit" if col == SEMI else col
            if col == SEMI and all(c["capped"] for c in cs):
                ax.plot(x, y, markers[col], ls="--", label=f"{name} (stable at the cap: a lower bound)")
            else:
                ax.errorbar(x, y, yerr=[lo, hi], marker=markers[col], capsize=3, label=name)
        eu = [c for c in cells if c["table"] == table and c["integrator"] == "euler" and c["dt_max"]]
        if len(eu) >= 1:
            x = np.array(sorted(c[key] for c in eu))
            ref = eu[len(eu) // 2]
            p = 1 if key == "h" else -1
            law = "μh/γ law" + (" (∝ h)" if p == 1 else " (∝ 1/γ)")
            ax.plot(x, ref["dt_max"] * (x / ref[key]) ** p, "k:", label=law)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel("largest stable Δt")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_xlabel("chord length h = π/M  (γ = 1)")
    axes[1].set_xlabel(f"surface tension γ  (M = {M_GAMMA})")
    fig.suptitle(f"Perturbed semicircle ε = {EPS}, k = {MODE}, S = {S:g}: stable if ρ does not grow in {N_STEPS} steps")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="Euler and semi-implicit Euler at M = 16, 32, 64, γ = 1, no adaptive runs (for the tests)")
    ap.add_argument("--out", default="out/stability")
    ap.add_argument("--workers", type=int, default=0,
                    help="run the trials on N Dask worker processes (the sweep engine; default 0: one after another)")
    args = ap.parse_args(argv)
    # Runs beyond the limit fail by design; the criterion reports them, not the log.
    lib_log = logging.getLogger("ngslimb")
    level = lib_log.level
    lib_log.setLevel(logging.ERROR)
    try:
        return _main(args)
    finally:
        lib_log.setLevel(level)


def _main(args):
    quick = args.quick
    wall0 = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # Run: the stability limits
    Ms, gammas = (MS_QUICK, GAMMAS_QUICK) if quick else (MS, GAMMAS)
    columns = ("euler", SEMI) if quick else COLUMNS
    print(f"# Stability limits: perturbed semicircle R0 = {R0:g}, ε = {EPS}, k = {MODE}, μ = {MU:g}, S = {S:g}; "
          f"MINI, n_axis = round(2M/π), maxh = {MAXH}")
    print(f"criterion: {N_STEPS} steps reach T = {N_STEPS}Δt, ρ_N ≤ ρ_0 and (ρ_N ≤ ρ_(N−{K_LAST}) or "
          f"ρ_N ≤ {FLOOR:g} ρ_0), ρ = max_i |r_(i+1) − 2r_i + r_(i−1)|\n")
    t_cells = time.perf_counter()
    cells, runs = stability_cells(Ms, gammas, columns, mesh_check=not quick, workers=args.workers)
    t_cells = time.perf_counter() - t_cells
    fits = _fits(cells, columns)
    semi_M = _semi_ratio([c for c in cells if c["table"] == "M"], "M")

    # Run: the adaptive pairs
    adaptive = []
    t_adapt = time.perf_counter()
    if not quick:
        eu = {c["M"]: c["dt_max"] for c in cells if c["table"] == "M" and c["integrator"] == "euler"}
        todo = [(M, *a) for M in ADAPTIVE_MS for a in ADAPTIVE] + [(max(ADAPTIVE_MS), *a) for a in ADAPTIVE_EXTRA]
        for a in _adaptive_runs(todo, args.workers):
            a["euler_limit"] = eu.get(a["M"], np.nan)
            a["mean_dt_over_euler"] = a["mean_dt"] / a["euler_limit"]
            adaptive.append(a)
    t_adapt = time.perf_counter() - t_adapt

    # Report
    _table([c for c in cells if c["table"] == "M"], "M", columns,
           "Largest stable Δt against M (γ = 1): stable–unstable bracket")
    _table([c for c in cells if c["table"] == "gamma"], "gamma", columns,
           f"Largest stable Δt against γ (M = {M_GAMMA}): stable–unstable bracket")
    checks = [c for c in cells if c["table"].startswith("mesh check")]
    for c in checks:
        ref = next(x for x in cells if x["table"] == "M" and x["M"] == c["M"] and x["integrator"] == "euler")
        print(f"\nmesh check, M = {c['M']}, Euler: uniform mesh of size h {_cell_text(c)}, graded (maxh = {MAXH}) "
              f"{_cell_text(ref)}: ratio of the estimates {c['dt_max'] / ref['dt_max']:.2f}")
    print("\n### Fitted exponents against the law Δt ∝ μ h / γ (slopes +1 in h, −1 in γ)\n")
    keys = ("slope_h", "slope_gamma", "C", "ratio_to_euler", "ratio_theory")
    print(markdown_table(
        ["integrator", "slope in h", "slope in γ", "Δt_max / (μh/γ)", "ratio to Euler", "linear theory"],
        [[col] + ["–" if np.isnan(f[k]) else f"{f[k]:.2f}" for k in keys] for col, f in fits.items()]))
    if semi_M:
        met = all(r >= SEMI_TARGET for r, _ in semi_M.values())
        print("\nsemi-implicit / explicit Euler limit per M: "
              + ", ".join(f"M = {M}: {'≥ ' if cap else ''}{r:.0f}×" for M, (r, cap) in semi_M.items())
              + f" — target ≥ {SEMI_TARGET:g}× {'met' if met else 'NOT met'} at every M"
              + (f" (stable at the cap {SEMI_CAP:g}× everywhere)" if all(cap for _, cap in semi_M.values()) else ""))
    if adaptive:
        print(f"\n### Adaptive pairs: first try Δt = {ADAPTIVE_DT0:g}, T = {ADAPTIVE_T:g}, γ = 1\n")
        header = ["M", "integrator", "rtol", "steps", "rejected", "solves", "mean Δt", "mean Δt / Euler limit",
                  "theory", "wave end / start", "ρ start", "ρ end", "ρ max", "RMS ρ end / start", "wall (s)"]
        print(markdown_table(header, [
            [str(a["M"]), a["integrator"], f"{a['rtol']:g}", str(a["nsteps"]), str(a["nrejected"]),
             str(a["nsolves"]), f"{a['mean_dt']:.4f}", f"{a['mean_dt_over_euler']:.2f}",
             f"{REAL_INTERVAL[a['integrator']] / 2:.2f}", f"{a['wave_decay']:.3f}", f"{a['rho0']:.2e}",
             f"{a['rho_end']:.2e}", f"{a['rho_max']:.2e}", f"{a['rho_rms_end'] / a['rho_rms0']:.2f}",
             f"{a['wall_s']:.1f}"] for a in adaptive]))

    # Files
    cell_rows = [{**c, "dt_stable": c["dt_stable"], "dt_unstable": c["dt_unstable"], "runs": len(c["runs"])}
                 for c in cells]
    write_csv(out / "stability.csv", cell_rows, CELL_FIELDS)
    write_csv(out / "stability_runs.csv", runs, RUN_FIELDS)
    if adaptive:
        write_csv(out / "stability_adaptive.csv", adaptive, ADAPTIVE_FIELDS)
    _plot(cells, columns, out / "stability.png")
    wall = time.perf_counter() - wall0
    nsolves = sum(r["nsolves"] for r in runs) + sum(a["nsolves"] for a in adaptive)
    print(f"\nwrote {out}/stability.csv, stability_runs.csv{', stability_adaptive.csv' if adaptive else ''}, "
          f"stability.png; {len(runs)} stability runs ({t_cells:.0f} s), adaptive {t_adapt:.0f} s, "
          f"{nsolves} Stokes solves, {wall:.0f} s in all")
    return {
        "rows_M": [c for c in cells if c["table"] == "M"],
        "rows_gamma": [c for c in cells if c["table"] == "gamma"],
        "mesh_check": checks,
        "fits": fits,
        "semi_ratio": semi_M,
        "adaptive": adaptive,
        "runs": runs,
        "wall_time": wall,
    }


if __name__ == "__main__":
    main()
