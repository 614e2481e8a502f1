"""Every code block of the README and the docs runs: the Python as it is, the ngslimb commands on short runs,
the scene file.

The two set-up commands (install, tests) are what CI itself runs; the README's
numbers of the paper's cases are checked against a run (the bud's at --runslow).
"""

import re
import shlex
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.cli import _parse_sets, main

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```(\w+)\n(.*?)```", README, flags=re.S)
DOC_BLOCKS = [(p.name, code) for p in sorted((ROOT / "docs").glob("*.md"))
              for lang, code in re.findall(r"```(\w+)\n(.*?)```", p.read_text(), flags=re.S) if lang == "python"]
# Short runs: two steps, no figures; the commands are otherwise as written.
SHORT = ["--set", "output.figures=[]", "--set", "output.animation=false", "--set", "output.vtk=false"]


def _commands():
    for lang, text in BLOCKS:
        if lang != "sh":
            continue
        for line in text.replace("\\\n", " ").splitlines():
            if line.startswith(".venv/bin/ngslimb "):
                yield shlex.split(line.split("#")[0])[1:]


def test_the_readme_has_its_two_set_up_commands_and_code_blocks():
    sh = [t for lang, t in BLOCKS if lang == "sh"]
    assert any(".venv/bin/pip install -e \".[test]\"" in t for t in sh)
    assert any(t.strip() == ".venv/bin/python -m pytest" for t in sh)
    assert sum(lang == "python" for lang, _ in BLOCKS) >= 2 and len(list(_commands())) >= 5
    assert DOC_BLOCKS  # the docs' front page shows a run


@pytest.mark.parametrize("k", range(sum(lang == "python" for lang, _ in BLOCKS)))
def test_python_blocks_run(k, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = [t for lang, t in BLOCKS if lang == "python"][k]
    exec(compile(code, f"README python block {k}", "exec"), {})


@pytest.mark.parametrize("name, code", DOC_BLOCKS, ids=[n for n, _ in DOC_BLOCKS])
def test_python_blocks_of_the_docs_run(name, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"docs/{name}", "exec"), {})


@pytest.mark.parametrize("argv", list(_commands()), ids=lambda a: " ".join(a)[:60])
def test_ngslimb_commands_run(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)  # the README's paths are relative to the checkout
    argv = list(argv)
    if argv[0] == "run":
        scene = nl.scenes.as_scene(argv[1]).with_values(_parse_sets(_sets(argv)))
        argv += ["--set", f"numerics.t_end={2 * scene.numerics['dt']!r}", *SHORT, "--out", str(tmp_path / "o"),
                 "--quiet"]
    elif argv[0] == "sweep":  # the same grid, each point two steps long, here in this process
        scene = nl.scenes.as_scene(argv[1]).with_values(_parse_sets(_sets(argv)))
        argv += ["--set", f"numerics.t_end={2 * scene.numerics['dt']!r}", "--workers", "0", "--out",
                 str(tmp_path / "s"), "--quiet"]
        if "--scheduler" in argv:
            del argv[argv.index("--scheduler"):argv.index("--scheduler") + 2]
    assert main(argv) == 0, argv


def _sets(argv):
    return [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]


def test_the_scene_file_of_the_readme_is_the_shipped_example():
    (text,) = [t for lang, t in BLOCKS if lang == "toml"]
    data = tomllib.loads(text)
    data["shape"]["base_dir"] = str(ROOT / "examples")
    shown = nl.Scene(**data)
    shipped = nl.Scene.from_toml(ROOT / "examples" / "my_bud.toml")
    assert shown.to_dict() == shipped.to_dict()


def _row(label):
    (line,) = [ln for ln in README.splitlines() if ln.startswith(f"| {label}")]
    return line


@pytest.mark.slow
def test_the_readmes_semicircle_numbers_are_a_run_of_it():
    res = nl.run("semicircle")
    (x0, y0), (xM, yM) = res.final_boundary[[0, -1]]
    assert f"(0, ∓{abs(y0):.7f})" in _row("end points") and abs(y0) == pytest.approx(yM, abs=1e-14)
    assert f"{res.mesh_vertices[0]} / {res.mesh_triangles[0]}" in _row("initial mesh")
    assert f"{res.mesh_vertices[-1]} / {res.mesh_triangles[-1]}" in _row("final mesh")
    bal = abs(res.area[-1] - res.area_expected[-1]) / res.area[-1]
    assert f"{bal:.1e}".replace("e-0", "e−") in _row("\\|area")


@pytest.mark.slow
def test_the_readmes_three_bumps_numbers_are_a_run_of_it():
    res = nl.run("three-bumps")
    (x0, y0), (xM, yM) = res.final_boundary[[0, -1]]
    assert f"(0, {y0:.6f}), (0, {yM:.6f})".replace("-", "−") in _row("end points")
    assert f"{res.mesh_vertices[0]} / {res.mesh_triangles[0]}" in _row("initial mesh")
    assert f"{res.mesh_vertices[-1]} / {res.mesh_triangles[-1]}" in _row("final mesh")
    bal = abs(res.area[-1] - res.area_expected[-1]) / res.area[-1]
    assert f"{bal:.1e}".replace("e-0", "e−") in _row("\\|area")
    assert np.isfinite(x0 + xM)
