"""Sweeps on Dask against the serial loop: speed-up, per-run overhead, and machine independence.

1. **Speed-up**: 16 runs of the paper's semicircle (M = 32, Δt = 5e−3) to t = 0.1 (20
   steps each, a γ axis × an S axis), one after another in this process
   (``workers = 0``) and on a ``LocalCluster`` of 2 processes, the cluster's start
   included and not.
2. **Overhead per run**: 48 runs of one step (M = 8) serially and on a warm 1-worker
   cluster: (Dask − serial) / runs, what a task costs beyond its run (pickling the
   scene, the scheduler's round trip, the row coming back).
3. **A cluster of workers started by hand** (``dask scheduler`` and two ``dask worker``
   processes against it, as on several machines), the sweep sent by
   ``ngslimb sweep --scheduler ADDRESS``: its table is compared with the serial one,
   every number bit for bit.

Prints a markdown table. Run::

    python benchmarks/sweep_scaling.py
"""

import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import distributed

import ngslimb as nl
from ngslimb.studies.engines import THREAD_ENV
from ngslimb.studies.sweep import sweep

NUMBERS = ("steps", "solves", "x0", "y0", "xM", "yM", "area", "area_expected", "vertices", "triangles",
           "max_radial_error", "min_chord", "max_chord", "max_abs_kappa")


def grid16():
    return {"physics.gamma": [0.25, 0.5, 1.0, 2.0], "physics.S": [0.5, 1.0, 2.0, 4.0]}


def scene16():
    return nl.scenes.load("semicircle").with_values({"numerics.t_end": 0.1})


def _table(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def by_hand(tmp: Path) -> tuple[float, bool]:
    """A scheduler and two workers as separate processes; the CLI's sweep against them."""
    sched_file = tmp / "scheduler.json"
    env = {**os.environ, **THREAD_ENV}
    dask = str(Path(sys.executable).with_name("dask"))
    procs = [subprocess.Popen([dask, "scheduler", "--scheduler-file", str(sched_file), "--port", "0",
                               "--no-dashboard"], env=env, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(100):
            if sched_file.exists():
                break
            time.sleep(0.1)
        for i in range(2):
            procs.append(subprocess.Popen([dask, "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                                           "--nworkers", "1", "--name", f"w{i}", "--no-dashboard"], env=env,
                                          stderr=subprocess.DEVNULL))
        import json

        address = json.loads(sched_file.read_text())["address"]
        with distributed.Client(address) as c:
            c.wait_for_workers(2, timeout=60)
        t0 = time.perf_counter()
        args = [str(Path(sys.executable).with_name("ngslimb")), "sweep", "semicircle", "--set", "numerics.t_end=0.1",
                "--grid", "physics.gamma=0.25,0.5,1,2", "--grid", "physics.S=0.5,1,2,4", "--scheduler", address,
                "--out", str(tmp / "byhand"), "-q"]
        subprocess.run(args, check=True, env=env)
        wall = time.perf_counter() - t0
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    return wall, _table(tmp / "byhand" / "sweep.csv")


def main():
    tmp = Path(tempfile.mkdtemp(prefix="ngslimb-sweep-"))
    rows = []
    # 1. Speed-up
    t0 = time.perf_counter()
    ser = sweep(scene16(), grid16(), out=tmp / "serial", workers=0, progress=False)
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    par = sweep(scene16(), grid16(), out=tmp / "dask2", workers=2, progress=False)
    t_dask = time.perf_counter() - t0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None, env=THREAD_ENV) as cl, \
            distributed.Client(cl) as client:
        client.run(lambda: __import__("ngslimb.simulate"))  # warm: NGSolve imported on the workers
        t0 = time.perf_counter()
        warm = sweep(scene16(), grid16(), out=tmp / "dask2warm", client=client, progress=False)
        t_warm = time.perf_counter() - t0
    same = all(a[k] == b[k] for a, b in zip(ser.rows, par.rows, strict=True) for k in NUMBERS) and all(
        a[k] == b[k] for a, b in zip(ser.rows, warm.rows, strict=True) for k in NUMBERS)
    run_s = sum(r["wall_time_s"] for r in ser.rows)
    rows.append(("16 semicircle runs (20 steps each)", f"{t_serial:.2f}", f"{t_dask:.2f}", f"{t_warm:.2f}",
                 f"{t_serial / t_dask:.2f}×", f"{t_serial / t_warm:.2f}×", str(same)))

    # 2. Overhead per run
    tiny = nl.scenes.load("semicircle").with_values({"shape.M": 8, "numerics.t_end": 0.005})
    g = {"physics.gamma": [0.5 + 0.01 * i for i in range(48)]}
    sweep(tiny, {"physics.gamma": [1.0]}, workers=0, progress=False)  # warm this process
    t0 = time.perf_counter()
    sweep(tiny, g, workers=0, progress=False)
    t_s = time.perf_counter() - t0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None, env=THREAD_ENV) as cl, \
            distributed.Client(cl) as client:
        sweep(tiny, {"physics.gamma": [1.0]}, client=client, progress=False)  # warm the worker
        t0 = time.perf_counter()
        sweep(tiny, g, client=client, progress=False)
        t_d = time.perf_counter() - t0
    overhead_ms = 1e3 * (t_d - t_s) / len(g["physics.gamma"])

    # 3. By hand
    t_hand, hand = by_hand(tmp)
    ser_tab = _table(tmp / "serial" / "sweep.csv")
    same_hand = all(a[k] == b[k] for a, b in zip(ser_tab, hand, strict=True) for k in NUMBERS)
    workers_seen = sorted({r["worker"] for r in hand})

    print("\n| grid | serial (s) | LocalCluster 2 (s, with start) | warm 2 workers (s) | speed-up | warm | "
          "same numbers |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(f"| same 16, scheduler + 2 workers by hand (`--scheduler`) | {t_serial:.2f} | {t_hand:.2f} (CLI process) "
          f"| – | {t_serial / t_hand:.2f}× | – | {same_hand} |")
    run_w = sum(r["wall_time_s"] for r in warm.rows)
    print(f"\nsum of the 16 runs' own wall times: serial {run_s:.2f} s, on the 2 warm workers {run_w:.2f} s "
          f"(two runs at once on two cores each run {run_w / run_s:.2f}× slower); by-hand workers: {workers_seen}")
    print(f"overhead per run on Dask: {overhead_ms:.1f} ms (48 one-step runs: serial {t_s:.2f} s, "
          f"1 warm worker {t_d:.2f} s)")


if __name__ == "__main__":
    main()
