"""What a notebook shows (ngslimb.output.display): a scene and a result as HTML tables, registered with IPython."""

from types import SimpleNamespace

import pytest

pytest.importorskip("ngsolve")
import ngslimb as nl
from ngslimb.output.display import register_notebook_display

QUICK = {"shape.M": 12, "numerics.t_end": 0.02}


class _Formatter:
    """IPython's HTML formatter, as far as the display registers with it."""

    def __init__(self):
        self.types = {}

    def for_type(self, cls, func):
        self.types[cls] = func


def test_a_result_and_a_scene_show_as_tables_in_a_notebook():
    html = _Formatter()
    shell = SimpleNamespace(display_formatter=SimpleNamespace(formatters={"text/html": html}))
    assert register_notebook_display(shell) and set(html.types) == {nl.Result, nl.Scene}
    assert not register_notebook_display()  # no IPython kernel here: nothing to register with
    res = nl.run(nl.scenes.load("semicircle").with_values(QUICK))
    h = html.types[nl.Result](res)
    assert "<table>" in h and "finished" in h and "end points" in h and "exact radius" in h
    s = html.types[nl.Scene](res.scene)
    assert "numerics.integrator" in s and "shape.M" in s and "Γ1(0)" in s
    assert repr(res).startswith("Result('semicircle', status='finished'")
