"""The progress line (ngslimb.output.progress): redrawn on a terminal, a line every 10 % into a log."""

import io

import numpy as np
import pytest

pytest.importorskip("ngsolve")
import ngslimb as nl
from ngslimb.output.progress import ProgressBar


@pytest.mark.parametrize("live", [True, False])
def test_progress_on_a_terminal_and_in_a_log(live):
    out = io.StringIO()
    sc = nl.scenes.load("semicircle").with_values({"shape.M": 12, "numerics.t_end": 0.1})
    nl.simulate(sc, observers=[ProgressBar(sc.numerics["t_end"], stream=out, live=live)])
    text = out.getvalue()
    assert "100.0%" in text
    if live:
        assert "\r" in text and text.count("\n") == 1  # one line, redrawn
    else:
        lines = text.strip().split("\n")
        assert 3 <= len(lines) <= 12 and "\r" not in text  # a line every 10 %: 20 steps, 11 lines


def test_the_last_line_shows_the_last_step_size_and_mesh():
    # A Ctrl-C after step 2 of a constant-S run: its last state has no step (dt = 0) and no mesh.
    out = io.StringIO()
    sc = nl.scenes.load("semicircle").with_values({"shape.M": 12, "numerics.t_end": 0.1})

    def interrupt(stepper):
        if stepper.nsteps == 2:
            raise KeyboardInterrupt

    res = nl.simulate(sc, callback=interrupt, observers=[ProgressBar(0.1, stream=out, live=False)])
    assert res.interrupted and np.isnan(res.diagnostics["vertices"][-1]) and res.diagnostics["dt"][-1] == 0
    last = out.getvalue().strip().split("\n")[-1]
    assert "t = 0.01 " in last and "dt = 0.005 " in last, last
    assert last.endswith(f"vertices = {int(res.diagnostics['vertices'][-2])}"), last
