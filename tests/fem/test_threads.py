"""NGSolve's process settings (ngslimb.fem.threads): the profiler's timer message silenced at its source."""

import subprocess
import sys

import pytest

pytest.importorskip("ngsolve")


@pytest.mark.slow  # two processes that each build 8200 spaces (2 s); the CLI's side: test_quiet_run_prints_nothing
def test_quiet_silences_ngsolves_timer_message_at_its_source():
    code = ("import ngsolve as ng, sys\n"
            "from ngslimb.fem.threads import quiet_profiler\n"
            "if sys.argv[1] == 'quiet': quiet_profiler()\n"
            "mesh = ng.Mesh(ng.unit_square.GenerateMesh(maxh=0.5))\n"
            "for _ in range(8200): ng.H1(mesh, order=1)\n")
    loud = subprocess.run([sys.executable, "-c", code, "loud"], capture_output=True, text=True, check=True)
    quiet = subprocess.run([sys.executable, "-c", code, "quiet"], capture_output=True, text=True, check=True)
    assert "no more timer available" in loud.stderr + loud.stdout
    assert quiet.stderr + quiet.stdout == ""
