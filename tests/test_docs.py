"""The docs (Sphinx: the guide, the results pages, the notebooks rendered, the API reference): every module
in the reference, every results page in its index and saying what it asks, how to regenerate it and where
it ran; every file, page and script the README and the docs name exists, and every regenerating command
parses with its script's own arguments (the examples' quick forms run in tests/runs); built without warnings.
"""

import argparse
import importlib
import importlib.util
import inspect
import pkgutil
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import ngslimb

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
RESULTS = DOCS / "results"
#: The pages written by hand: the README (the guide), the docs' own pages, the benchmarks' notes.
PAGES = [ROOT / "README.md", ROOT / "benchmarks" / "README.md"] + sorted(
    p for p in DOCS.rglob("*.md") if not {"_build", "generated", "notebooks"} & set(p.relative_to(DOCS).parts))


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
    assert (tmp_path / "html" / "guide.html").exists() and (tmp_path / "html" / "benchmarks.html").exists()
    assert all((tmp_path / "html" / "results" / f"{p.stem}.html").exists() for p in RESULTS.glob("*.md"))


def test_every_results_page_is_in_the_index_and_says_what_where_and_how():
    index = (RESULTS / "index.md").read_text()
    toctree = re.search(r"```{toctree}(.*?)```", index, flags=re.S).group(1).split()
    pages = sorted(p.stem for p in RESULTS.glob("*.md") if p.stem != "index")
    assert sorted(toctree[1:]) == pages  # the first word is the :hidden: option
    for name in pages:
        text = (RESULTS / f"{name}.md").read_text()
        assert f"]({name}.md)" in index, f"{name} has no row in the results index"
        for part in ("**What it asks.**", "**Regenerate.**", "**Where and when.**"):
            assert part in text, (name, part)
        assert re.search(r"^\|.*\|$", text, flags=re.M), f"{name} has no table"
    front = (DOCS / "index.md").read_text()
    for entry in ("guide", "results/index", "benchmarks", "api"):
        assert re.search(rf"^{re.escape(entry)}$", front, flags=re.M), entry


def _spans(text):
    """Inline code spans and the lines of code blocks of a markdown page."""
    blocks = re.findall(r"```\w*\n(.*?)```", text, flags=re.S)
    rest = re.sub(r"```\w*\n.*?```", "", text, flags=re.S)
    return re.findall(r"`([^`\n]+)`", rest) + [ln for b in blocks for ln in b.replace("\\\n", " ").splitlines()]


def _named_paths():
    """(page, path) for every path of the checkout a page names: code spans and links."""
    for page in PAGES:
        text = page.read_text()
        for span in _spans(text):
            for word in span.split():
                word = word.strip("(),;:")
                if re.fullmatch(r"(ngslimb|tests|examples|benchmarks|docs)/[\w./-]+", word) \
                        and not re.search(r"LAYER|MODULE|NAME|_build", word):
                    yield page, ROOT / word
        for link in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
            if "://" not in link:
                yield page, page.parent / link


@pytest.mark.parametrize("page, path", list(_named_paths()),
                         ids=lambda x: str(Path(x).relative_to(ROOT)) if isinstance(x, Path) else str(x))
def test_every_path_a_page_names_exists(page, path):
    assert path.exists(), f"{page.relative_to(ROOT)} names {path}, which does not exist"


def _regenerating_commands():
    """(page, folder, script, args) of every ``python examples/NAME.py ARGS`` or ``python benchmarks/...``."""
    found = set()
    for page in PAGES:
        for span in _spans(page.read_text()):
            for m in re.finditer(r"python (examples|benchmarks)/([a-z_0-9]+)\.py((?: [^`|;]*?)?)(?=$|[`|;])", span):
                args = tuple(a for a in shlex.split(m.group(3)) if a)
                found.add((str(page.relative_to(ROOT)), m.group(1), m.group(2), args))
    return sorted(found)


class _Parsed(Exception):
    pass


@pytest.mark.parametrize("page, folder, script, args", _regenerating_commands(),
                         ids=lambda x: " ".join(x) if isinstance(x, tuple) else str(x))
def test_every_regenerating_command_parses_with_its_script(page, folder, script, args, monkeypatch):
    pytest.importorskip("ngsolve")
    path = ROOT / folder / f"{script}.py"
    assert path.exists(), f"{page}: {path} does not exist"
    spec = importlib.util.spec_from_file_location(f"_docs_{folder}_{script}", path)
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.syspath_prepend(str(path.parent))
    spec.loader.exec_module(mod)
    if not inspect.signature(mod.main).parameters:  # a script without options
        assert not args, f"{page}: {folder}/{script}.py takes no arguments, got {args}"
        return
    real = argparse.ArgumentParser.parse_args

    def parse_only(self, argv=None, namespace=None):
        raise _Parsed(real(self, argv, namespace))

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_only)
    for argv in (list(args), ["--quick"]) if folder == "examples" else (list(args),):
        with pytest.raises(_Parsed):
            mod.main(argv)  # SystemExit (2) if the script does not know an argument
    if folder == "examples":  # its quick form runs in the default suite or with --runslow
        tests = [p.read_text() for p in (ROOT / "tests").rglob("test_*.py")]
        assert any(f'load_example("{script}")' in t and '"--quick"' in t for t in tests), script
