"""What every key means (ngslimb.scene.keys): the commented templates and ``ngslimb keys``."""

import tomllib

import pytest

pytest.importorskip("ngsolve")
import ngslimb as nl
from ngslimb.cli import main
from ngslimb.curve.shapes import SHAPES
from ngslimb.scene.keys import MEANING, SHAPE_MEANING, commented_toml
from ngslimb.scene.schema import SECTIONS, shape_schema


@pytest.mark.parametrize("name", sorted(nl.scenes.BUILTIN))
def test_scenes_prints_a_commented_template_with_every_key(name, capsys):
    assert main(["scenes", name]) == 0
    text = capsys.readouterr().out
    scene = nl.scenes.load(name)
    again = nl.Scene(**tomllib.loads(text))
    assert again.to_dict() == scene.to_dict()
    assigned = [line for line in text.splitlines() if "=" in line and not line.startswith("#")]
    assert all("  # " in line for line in assigned)  # every key says what it is
    d = scene.to_dict()
    tables = [sec for sec in d.values() if isinstance(sec, dict)] + list(d.get("fields", {}).values())
    # [fields] holds one table per field: its keys are lines, the section itself is none.
    assert len(assigned) == 1 + sum(len(sec) for sec in tables) - len(d.get("fields", {}))
    assert text.startswith(f"# {name}: ")
    assert commented_toml(scene) == text


def test_every_key_has_a_meaning_and_keys_lists_it(capsys):
    for section, schema in SECTIONS.items():
        assert {f"{section}.{k}" for k in schema} <= set(MEANING)
    for kind in SHAPES:
        assert set(shape_schema(kind)) <= set(SHAPE_MEANING)
    assert main(["keys"]) == 0
    listed = {line.split()[0] for line in capsys.readouterr().out.splitlines() if line.strip()}
    assert set(MEANING) <= listed and "shape.file" in listed and "shape.R0" in listed


def _switched(text: str) -> str:
    """A template with its [shape] keys replaced by the commented-out ones, as its comment says."""
    head, _, rest = text.partition("[shape]\n")
    shape, _, tail = rest.partition("\n\n")
    keys = [line[2:] for line in shape.splitlines() if line.startswith("# ") and " = " in line.split("  # ")[0]]
    return head + "[shape]\n" + "\n".join(keys) + "\n\n" + tail


@pytest.mark.parametrize("name", ["tip-growth", "three-bumps", "my_bud"])
def test_a_template_switches_between_a_traced_outline_and_a_starting_curve(name, tmp_path, capsys):
    # ngslimb scenes tip-growth > my_bud.toml in the checkout's top folder, the outline keys taken instead.
    from conftest import EXAMPLES

    (tmp_path / "examples").symlink_to(EXAMPLES)
    assert main(["scenes", str(EXAMPLES / "my_bud.toml") if name == "my_bud" else name]) == 0
    text = capsys.readouterr().out
    switched = _switched(text)
    assert switched != text
    (tmp_path / "mine.toml").write_text(switched)
    sc = nl.Scene.from_toml(tmp_path / "mine.toml")
    if name == "my_bud":
        assert sc.shape == {"kind": "semicircle", "M": 64, "R0": 1.0, "symmetry": "planar"}
    else:
        assert sc.shape["kind"] == "points" and sc.shape["resample"] and sc.shape["file"].endswith("bud.csv")
        assert sc.make_boundary().M == sc.shape["M"] == 64 and sc.warnings == []
