"""The README is the user's guide and every code block of it and of the docs runs: the Python as it is,
the ngslimb commands on short runs, the scene file.

The guide is at most 400 lines, in its sections; its key table is every key of the schema with its
default and every name of its registry; its layout lists every folder of the package, bottom to top.
The two set-up commands (install, tests) are what CI itself runs; the paper's cases are checked against
a run (at --runslow) within the spread the installs seen so far give.
"""

import importlib
import pkgutil
import re
import shlex
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.cli import _parse_sets, main
from ngslimb.curve.shapes import SHAPES
from ngslimb.model.fieldspec import CONDITIONS, FIELD_KEYS, FORMS
from ngslimb.registry import Registry
from ngslimb.scene.schema import SECTIONS, parse_value, shape_schema

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```(\w+)\n(.*?)```", README, flags=re.S)
#: The docs' own pages (not the build, the API pages or the copied notebooks).
DOC_PAGES = sorted(p for p in (ROOT / "docs").rglob("*.md")
                   if not {"_build", "generated", "notebooks"} & set(p.relative_to(ROOT / "docs").parts))
DOC_BLOCKS = [(str(p.relative_to(ROOT / "docs")), code) for p in DOC_PAGES
              for lang, code in re.findall(r"```(\w+)\n(.*?)```", p.read_text(), flags=re.S) if lang == "python"]
# Short runs: two steps, no figures; the commands are otherwise as written.
SHORT = ["--set", "output.figures=[]", "--set", "output.animation=false", "--set", "output.vtk=false"]
SECTIONS_OF_THE_GUIDE = ["Set up", "Tutorial", "What a run writes", "Choosing numerics", "Keys",
                         "Python and notebooks", "Fields", "Sweeps", "Accuracy on request", "Layout"]


def _section(title):
    return README.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]


def _commands():
    for lang, text in BLOCKS:
        if lang != "sh":
            continue
        for line in text.replace("\\\n", " ").splitlines():
            if line.startswith(".venv/bin/ngslimb "):
                yield shlex.split(line.split("#")[0])[1:]


def test_the_readme_is_a_guide_of_at_most_400_lines_in_its_sections():
    assert len(README.splitlines()) <= 400
    assert re.findall(r"^## (.+)$", README, flags=re.M) == SECTIONS_OF_THE_GUIDE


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
    names = {}
    exec(compile(code, f"README python block {k}", "exec"), names)
    if "plot_field" in code:  # a field worth a figure: more than round-off about a constant
        values = np.concatenate([np.ravel(c.get_array()) for c in names["ax"].collections
                                 if c.get_array() is not None and np.size(c.get_array()) > 10])
        assert np.ptp(values) > 0.1 * np.abs(values).max(), (values.min(), values.max())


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


# --- the key table -------------------------------------------------------------------------------

def _cells(line):
    """The cells of a table row (``\\|`` is a bar inside a cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def _key_rows():
    """``{key: (meaning, [defaults as written])}`` of the README's key table; the keys of a row share it."""
    rows = {}
    for line in _section("Keys").splitlines():
        if not line.startswith("| `"):
            continue
        key_cell, meaning, default_cell = _cells(line)
        keys = re.findall(r"`([^`]+)`", key_cell)
        defaults = re.findall(r"`([^`]+)`", default_cell)
        for i, key in enumerate(keys):
            assert key not in rows, f"{key} has two rows"
            mine = [defaults[i]] if len(keys) > 1 and len(defaults) == len(keys) else defaults
            rows[key] = (meaning, mine, default_cell)
    return rows


def _expected_keys():
    """``{key: [defaults]}`` from the schema: every shape kind's keys, every section's, every field key."""
    keys = {"shape.kind": []}
    for kind in SHAPES:
        for name, (_, default) in shape_schema(kind).items():
            keys.setdefault(f"shape.{name}", []).append(default)
    for section, schema in SECTIONS.items():
        keys.update({f"{section}.{name}": [default] for name, (_, default) in schema.items()})
    keys.update({f"fields.NAME.{name}": [default] for name, default in FIELD_KEYS.items()})
    return keys


def _same(written, default):
    value = parse_value(written)
    return value == default and isinstance(value, bool) == isinstance(default, bool)


def test_the_key_table_has_every_key_with_its_default():
    rows, expected = _key_rows(), _expected_keys()
    assert set(rows) == set(expected), (set(expected) - set(rows), set(rows) - set(expected))
    for key, defaults in expected.items():
        _, written, cell = rows[key]
        if not defaults:
            assert "required" in cell, key
            continue
        for default in defaults:  # a shape key's default may differ by kind: each one is shown
            assert any(_same(w, default) for w in written), (key, default, written)
        assert all(any(_same(w, d) for d in defaults) for w in written), (key, written, defaults)


def _registries():
    found = {}
    for mod in pkgutil.walk_packages(nl.__path__, "ngslimb."):
        if mod.name.endswith("__main__"):
            continue
        for value in vars(importlib.import_module(mod.name)).values():
            if isinstance(value, Registry):
                found[value.key] = value
    return found


def test_the_key_table_names_every_choice():
    rows = _key_rows()
    registries = _registries()
    assert {"numerics.element", "numerics.integrator", "numerics.remesh", "numerics.inverse"} <= set(registries)
    for key, registry in registries.items():
        meaning = rows[key][0]
        section, short = key.split(".", 1)
        boolean = section in SECTIONS and SECTIONS[section][short][0] is bool
        for name in registry:  # a bool key's registry names its two sides in words
            assert (name if boolean else f"`{name}`") in meaning, (key, name)
    for kind in SHAPES:
        assert f"`{kind}`" in rows["shape.kind"][0], kind
    assert all(f"`{form}`" in rows["fields.NAME.form"][0] for form in FORMS)
    assert all(f"`{{{c} = ...}}`" in rows["fields.NAME.gamma1"][0] for c in CONDITIONS)


def test_the_layout_lists_every_folder_bottom_to_top():
    layout = _section("Layout")
    listed = re.findall(r"^- `ngslimb/(\w+)/`", layout, flags=re.M)
    folders = {p.name for p in (ROOT / "ngslimb").iterdir() if (p / "__init__.py").exists()}
    assert set(listed) == folders
    layers = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]["layers"]
    assert listed == [layer for layer in reversed(layers) if layer in folders]
    for top in ("tests", "examples", "benchmarks", "docs"):
        assert f"- `{top}/`" in layout, top


# --- the paper's cases ---------------------------------------------------------------------------

def _paper(label, column):
    """A cell of the README's table of the paper's cases: column 1 the semicircle, 2 three-bumps."""
    (line,) = [ln for ln in _section("Tutorial").splitlines() if ln.startswith(f"| {label}")]
    return _cells(line)[column].replace("−", "-")


def _range(text):
    """``a … b``, ``a–b`` or ``a`` as (a, b)."""
    parts = re.split(r"\s*[…–]\s*", text.strip())
    return float(parts[0]), float(parts[-1])


def _mesh_cell(text):
    """``v0 / t0 → v1 / t1`` (v1, t1 possibly ranges) as ((v0, v0), (t0, t0)), ((v1lo, v1hi), (t1lo, t1hi))."""
    first, last = text.split("→")
    return [tuple(_range(part) for part in side.split(" / ")) for side in (first, last)]


def _within(value, bounds):
    return bounds[0] <= value <= bounds[1]


def _check_meshes(res, cell):
    (v0, t0), (v1, t1) = _mesh_cell(cell)
    assert _within(res.mesh_vertices[0], v0) and _within(res.mesh_triangles[0], t0), cell
    assert _within(res.mesh_vertices[-1], v1) and _within(res.mesh_triangles[-1], t1), (
        cell, res.mesh_vertices[-1], res.mesh_triangles[-1])


@pytest.mark.slow
def test_the_readmes_semicircle_is_a_run_of_it():
    res = nl.run("semicircle", progress=False)
    sc = res.scene
    R = sc.shape["R0"] * (1 + sc.physics["S"] * sc.numerics["dt"] / 2) ** res.nsteps  # forward Euler, exactly
    P = res.final_boundary[[0, -1]]
    assert np.abs(P[:, 0]).max() < 1e-12 and np.abs(np.abs(P[:, 1]) - R).max() < 1e-12
    assert f"(0, ∓{R:.7f})" in _paper("end points", 1)
    _check_meshes(res, _paper("mesh", 1))
    bal = abs(res.area[-1] - res.area_expected[-1]) / res.area[-1]
    assert _paper("\\|area", 1).startswith(f"{bal:.1e}".replace("e-0", "e-"))


@pytest.mark.slow
def test_the_readmes_three_bumps_is_a_run_of_it_within_the_installs_spread():
    res = nl.run("three-bumps", progress=False)
    (x0, y0), (xM, yM) = res.final_boundary[[0, -1]]
    bottom, top = re.findall(r"\(0, (\S+ … \S+)\)", _paper("end points", 2))
    assert abs(x0) < 1e-12 and abs(xM) < 1e-12 and _within(y0, _range(bottom)) and _within(yM, _range(top)), (y0, yM)
    _check_meshes(res, _paper("mesh", 2))
    bal = abs(res.area[-1] - res.area_expected[-1]) / res.area[-1]
    assert _within(float(f"{bal:.1e}"), _range(_paper("\\|area", 2))), bal
