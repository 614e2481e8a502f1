"""The API reference (Sphinx, numpydoc, the notebooks rendered): every module in it, built without warnings."""

import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import ngslimb

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_every_module_is_in_the_reference_and_has_a_docstring():
    lines = (DOCS / "api.rst").read_text().splitlines()
    listed = {line.strip() for line in lines if line.strip().split(".")[0] == "ngslimb" and " " not in line.strip()}
    modules = {m.name for m in pkgutil.walk_packages(ngslimb.__path__, "ngslimb.")
               if not m.name.rsplit(".", 1)[-1].startswith("_")} | {"ngslimb"}
    assert modules == listed, (modules - listed, listed - modules)
    for name in sorted(modules):
        assert (importlib.import_module(name).__doc__ or "").strip(), f"{name} has no module docstring"


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    pytest.importorskip("myst_nb")
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(DOCS),
                        str(tmp_path / "html")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "html" / "notebooks" / "paper_cases.html").exists()
    assert (tmp_path / "html" / "generated" / "ngslimb.output.runner.html").exists()
