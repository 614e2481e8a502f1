"""The notebooks of examples/notebooks: committed without outputs, valid, and they run (nbclient, a real kernel).

The test suite runs them with NGSLIMB_QUICK=1 (the same cells, shorter runs), with
``--runslow`` (a kernel and its imports cost more than the default suite's minute
allows); their code is checked here either way, and the README's Python, which uses
the same calls, runs in the default suite.
"""

import ast
import os
import re
from pathlib import Path

import pytest
from conftest import EXAMPLES

nbformat = pytest.importorskip("nbformat")

NOTEBOOKS = sorted((EXAMPLES / "notebooks").glob("*.ipynb"))
NAMES = [p.stem for p in NOTEBOOKS]

#: What a notebook may write to stderr: the progress line of a run (ngslimb.output.progress), nothing else.
PROGRESS = re.compile(r"\[[#-]+\] +\d+\.\d%  t = \S+  dt = \S+  area = \S+  vertices = \S+ *")


def not_progress(text: str) -> list[str]:
    """The pieces of stderr text that are not progress lines (a warning, a log message)."""
    return [p for p in re.split(r"[\r\n]", text) if p.strip() and not PROGRESS.fullmatch(p)]


def test_the_five_notebooks_are_there_without_outputs():
    assert NAMES == ["convergence", "custom_growth", "fit_growth", "paper_cases", "speed_accuracy"]
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert code and all(not c.outputs and c.execution_count is None for c in code), path.name
        for c in code:
            ast.parse(c.source)  # plain Python: no magics that need IPython
        assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# ")


def _execute(path: Path):
    pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    env = {"NGSLIMB_QUICK": "1", "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
                       ).execute()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    # No cell warns: a Python warning, or a log message, on stderr is a problem of the notebook.
    stderr = "".join(o.text for o in outputs if o.output_type == "stream" and o.name == "stderr")
    assert not not_progress(stderr), f"{path.name} wrote to stderr: {not_progress(stderr)}"
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert images, f"{path.name} drew no figure inline"
    return nb, outputs


def test_progress_lines_are_told_from_warnings():
    line = "[###############---------------]  50.0%  t = 0.002  dt = 0.002  area = 1.5885  vertices = 573   "
    assert not_progress(f"\r{line}\r{line}\n") == []
    warning = "/x/convergence.py:105: RuntimeWarning: divide by zero encountered in log"
    assert not_progress(f"\r{line}\n{warning}\n  return float(np.polyfit(...))\n") == [
        warning, "  return float(np.polyfit(...))"]


@pytest.mark.slow
def test_paper_cases_notebook_runs_with_its_figures_inline():
    nb, outputs = _execute(NOTEBOOKS[NAMES.index("paper_cases")])
    html = [o for o in outputs if "text/html" in o.get("data", {})]
    assert any("ngslimb scene: semicircle" in o["data"]["text/html"] for o in html)
    assert any("ngslimb result: three-bumps" in o["data"]["text/html"] for o in html)
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "|radius - R0 (1 + S dt/2)^N| = " in text


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in NAMES if n != "paper_cases"])
def test_every_notebook_runs(name):
    nb, outputs = _execute(NOTEBOOKS[NAMES.index(name)])
    if name == "convergence":  # every fitted order a number (an error of 0 at a level would give nan)
        tables = [o["data"]["text/markdown"] for o in outputs if "text/markdown" in o.get("data", {})]
        orders = [line.rsplit("|", 2)[1] for t in tables for line in t.splitlines()[2:]]
        assert len(orders) == 3 and all(float(x) > 1 for x in orders), orders
