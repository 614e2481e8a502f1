"""ngslimb against a FreeFem++ implementation of the same algorithm, timed in one run.

The paper's semicircle (M = 32, Δt = 5e−3, 100 steps) as whole processes, best of 3:

- FreeFem++ (``../shared/peers/freefem/semicircle.edp``, the paper's algorithm with
  MINI and UMFPACK; needs ``FreeFem++-nw`` on the PATH: ``apt-get install freefem++``),
  its self-intersection check off (``-chk 0``: ngslimb checks every step all the same);
- ``ngslimb run semicircle`` with outputs off, on the default path (a new mesh every
  step, the paper's), with ``remesh = "when-needed"`` (the moving mesh) and with
  ``remesh = "per-step"``.

Per step: the 100-step process's wall time less that of the same process for one step
(start-up, the first mesh and solve), over the other 99 steps. Also the end
points of each (the paper's: ±1.6466685).

Prints a markdown table. Run::

    python benchmarks/peer_freefem.py [--peer DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PEER = Path(__file__).resolve().parents[2] / "shared" / "peers" / "freefem"
OFF = ["--set", "output.vtk=false", "--set", "output.figures=[]", "--set", "output.animation=false"]


def best_wall(cmd, cwd=None, env=None, n=3) -> tuple[float, str]:
    """Least wall time of `n` runs of `cmd` (seconds) and the last run's stdout."""
    best, out = float("inf"), ""
    for _ in range(n):
        t = time.perf_counter()
        p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=True)
        best, out = min(best, time.perf_counter() - t), p.stdout
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--peer", default=str(PEER), help="the FreeFem++ peer's folder")
    args = ap.parse_args(argv)
    ff = shutil.which("FreeFem++-nw")
    rows = []
    if ff is None:
        print("FreeFem++-nw is not installed (apt-get install freefem++): the peer's row is left out")
    else:
        peer = Path(args.peer)
        run, out = best_wall([ff, "semicircle.edp", "-v", "0", "-M", "32", "-dt", "0.005", "-N", "100", "-chk", "0"],
                             cwd=peer)
        start, _ = best_wall([ff, "semicircle.edp", "-v", "0", "-M", "32", "-dt", "0.005", "-N", "1", "-chk", "0"],
                             cwd=peer)
        m = re.search(r"A0=\(([^,]+),([^)]+)\) AM=\(([^,]+),([^)]+)\)", out)
        ends = f"({float(m[2]):.7f}, {float(m[4]):.7f})" if m else "?"
        rows.append(("FreeFem++ (the peer), new mesh every step", run, start, ends))
    exe = str(Path(sys.executable).with_name("ngslimb"))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (("ngslimb, new mesh every step (the default)", []),
                             ("ngslimb, remesh = per-step", ["--set", "numerics.remesh=per-step"]),
                             ("ngslimb, moving mesh (remesh = when-needed)", ["--set", "numerics.remesh=when-needed"])):
            cmd = [exe, "run", "semicircle", *OFF, *extra, "--out", tmp, "-q"]
            start, _ = best_wall(cmd + ["--set", "numerics.t_end=0.005"], env=env)
            run, _ = best_wall(cmd, env=env)
            s = json.loads((Path(tmp) / "summary.json").read_text())
            (_, y0), (_, yM) = s["endpoints"]
            rows.append((label, run, start, f"({y0:.7f}, {yM:.7f})"))
    print("\n| semicircle, M = 32, 100 steps | whole process (s) | 1 step (s) | ms per step | end points y0, yM |")
    print("|---|---|---|---|---|")
    for label, run, start, ends in rows:
        print(f"| {label} | {run:.2f} | {start:.2f} | {1e3 * (run - start) / 99:.1f} | {ends} |")
    if ff is not None and len(rows) > 1:
        per = {label: (run - start) / 99 for label, run, start, _ in rows}
        f = per[rows[0][0]]
        print("\nahead of FreeFem++ per step: " + ", ".join(f"{label.split(', ', 1)[1]} {f / v:.1f}×"
                                                        for label, v in list(per.items())[1:]))


if __name__ == "__main__":
    main()
