"""The progress line (ngslimb.output.progress): redrawn on a terminal, a line every 10 % into a log."""

import io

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
