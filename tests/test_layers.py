"""The package's folders are its layers: the contracts of pyproject.toml hold (import-linter, which also sees
imports inside functions), and no module imports another of the package inside a function."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "ngslimb"


def test_the_layers_contracts_are_kept():
    lint = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    if not Path(lint).exists():
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    r = subprocess.run([lint, "--no-cache", "--config", str(ROOT / "pyproject.toml")], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:]
    assert "2 kept, 0 broken" in r.stdout, r.stdout[-3000:]


def _function_level_imports_of_the_package(path: Path):
    """(line, module) of every import of ngslimb's own modules inside a function of `path`."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.ImportFrom) and (node.level > 0 or (node.module or "").startswith("ngslimb")):
                yield node.lineno, "." * node.level + (node.module or "")
            elif isinstance(node, ast.Import) and any(a.name.startswith("ngslimb") for a in node.names):
                yield node.lineno, node.names[0].name


def test_imports_inside_functions_are_for_third_party_packages_only():
    # A function-level import of the package's own modules would hide a circle or an upward import
    # from a reader (import-linter counts it all the same); they are for NGSolve, matplotlib, Dask.
    found = [f"{p.relative_to(ROOT)}:{line} {mod}" for p in sorted(PACKAGE.rglob("*.py"))
             for line, mod in _function_level_imports_of_the_package(p)]
    assert not found, found


def test_no_module_of_the_package_imports_its_facade():
    # ngslimb/__init__.py hands on the names of every layer; a module that imported it would import them all.
    found = []
    for p in sorted(PACKAGE.rglob("*.py")):
        if p.parent == PACKAGE and p.name in ("__init__.py", "__main__.py"):
            continue
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import) and any(a.name == "ngslimb" for a in node.names):
                found.append(f"{p.relative_to(ROOT)}:{node.lineno}")
            elif isinstance(node, ast.ImportFrom) and (node.module == "ngslimb" and node.level == 0 or (
                    node.module is None and node.level == len(p.relative_to(PACKAGE).parts))):
                found.append(f"{p.relative_to(ROOT)}:{node.lineno}")
    assert not found, found


def test_each_layer_is_a_folder_with_a_docstring():
    layers = [p for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()]
    assert {p.name for p in layers} == {"curve", "model", "mesh", "fem", "verify", "stepping", "simulation",
                                        "accuracy", "scene", "output", "studies"}
    for p in layers:
        assert ast.get_docstring(ast.parse((p / "__init__.py").read_text(encoding="utf-8"))), p.name
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert top == ["__init__.py", "__main__.py", "_version.py", "cli.py", "errors.py", "registry.py"], top
