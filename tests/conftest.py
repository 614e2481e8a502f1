"""Shared test set-up: ``--runslow`` opts in to paper-scale runs (NGSolve's pattern)."""

import os

import pytest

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
