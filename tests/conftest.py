"""Shared test set-up: ``--runslow`` opts in to paper-scale runs (NGSolve's pattern)."""

import importlib.util
import os
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="also run tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow") or os.environ.get("RUN_SLOW_TESTS"):
        return
    skip = pytest.mark.skip(reason="paper-scale run: use --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def load_example(name: str):
    """The module examples/<name>.py (examples are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
