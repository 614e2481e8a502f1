"""The points of a parameter study: axes of scene keys, combined by product or zipped, or a table.

A *point* is a dict ``{"section.key": value}`` of changes to one scene
(``Scene.with_values``). :class:`Grid` makes the list of points:

- ``axes``: ``{"physics.gamma": [0.1, 1, 10], "shape.M": [32, 64]}``, every combination
  (the product, first axis slowest, as nested loops in that order);
- ``zipped``: axes of one length that go together (``numerics.dt`` with ``numerics.t_end``),
  a single axis of the product;
- ``table``: an explicit list of points, e.g. read from a CSV or TOML table (:func:`read_points`);
  the product of the axes is taken with each of them.

On the command line an axis is ``KEY=V1,V2,...`` (:func:`parse_axis`); the values are
TOML literals as in ``--set`` (``1e-3``, ``"taylor-hood"`` or bare ``taylor-hood``,
``[0, 1]``), commas inside brackets, parentheses or quotes not separating
(``physics.S=1,min(1,x)``).
"""

from __future__ import annotations

import csv
import itertools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ParameterError
from ..scene.schema import parse_value

__all__ = ["Grid", "parse_axis", "read_points", "point_id"]


def _split_top_level(text: str) -> list[str]:
    """Split at the commas outside brackets, parentheses and quotes."""
    parts, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur).strip())
    return parts


def parse_axis(text: str) -> tuple[str, list]:
    """``"physics.gamma=0.1,1,10"`` → ``("physics.gamma", [0.1, 1, 10])``.

    Raises
    ------
    ParameterError
        No ``=``, no key, or an empty value.
    """

    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ParameterError(f"an axis is SECTION.KEY=V1,V2,..., got {text!r}")
    items = _split_top_level(values)
    if any(not v for v in items):
        raise ParameterError(f"axis {key}: an empty value in {values!r}")
    return key, [parse_value(v) for v in items]


def _typed(text: str):
    return parse_value(text.strip()) if text.strip() else None


def read_points(path) -> list[dict]:
    """Points from a table: a CSV file (a header of keys, one point per row; empty cells are
    left out) or a TOML file with an array of tables ``[[points]]``.

    Raises
    ------
    ParameterError
        Unreadable or empty table, naming the file.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the points: {exc}") from None
    if path.suffix == ".toml":
        try:
            points = tomllib.loads(text).get("points")
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: not valid TOML: {exc}") from None
        if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
            raise ParameterError(f"{path}: expected an array of tables [[points]]")
    else:
        rows = list(csv.DictReader(text.splitlines()))
        points = [{k.strip(): _typed(v) for k, v in r.items() if k and v is not None and v.strip()} for r in rows]
    if not points:
        raise ParameterError(f"{path}: no points")
    return [dict(p) for p in points]


def point_id(index: int, n: int) -> str:
    """The folder name of point `index` of `n`: ``p0007`` (zero-padded to sort as the table)."""
    return f"p{index:0{max(4, len(str(n - 1)))}d}"


@dataclass(frozen=True)
class Grid:
    """The points of a study: the product of `axes` × one `zipped` axis × the `table`.

    Parameters
    ----------
    axes : dict
        ``{"section.key": [values]}``, combined by product.
    zipped : dict
        ``{"section.key": [values]}`` of one common length, taken together.
    table : list of dict
        Explicit points (e.g. :func:`read_points`); each is combined with every point of the product.

    Examples
    --------
    >>> Grid({"physics.gamma": [0.1, 1.0]}, zipped={"numerics.dt": [1e-2, 1e-3],
    ...       "numerics.t_end": [0.1, 0.01]}).points()[1]
    {'physics.gamma': 0.1, 'numerics.dt': 0.001, 'numerics.t_end': 0.01}
    """

    axes: dict = field(default_factory=dict)
    zipped: dict = field(default_factory=dict)
    table: list = field(default_factory=list)

    def __post_init__(self):
        for name, axis in (("axis", self.axes), ("zipped axis", self.zipped)):
            for key, values in axis.items():
                if not isinstance(values, (list, tuple)) or not values:
                    raise ParameterError(f"{name} {key}: expected a non-empty list of values, got {values!r}")
        lengths = {len(v) for v in self.zipped.values()}
        if len(lengths) > 1:
            raise ParameterError("zipped axes need one length: "
                                 + ", ".join(f"{k} has {len(v)}" for k, v in self.zipped.items()))
        clash = set(self.axes) & set(self.zipped)
        if clash:
            raise ParameterError(f"{sorted(clash)[0]} is both an axis and a zipped axis")

    @classmethod
    def from_specs(cls, grid=(), zipped=(), points=None) -> "Grid":
        """From command-line specs: ``KEY=V1,V2`` strings and a points file."""
        axes = dict(parse_axis(g) for g in grid)
        zipped_axes = dict(parse_axis(z) for z in zipped)
        return cls(axes, zipped_axes, read_points(points) if points else [])

    @property
    def keys(self) -> list[str]:
        """Every key a point may set, in table order."""
        extra = [k for p in self.table for k in p]
        return list(dict.fromkeys([*self.axes, *self.zipped, *extra]))

    def points(self) -> list[dict]:
        """Every point, in the order of nested loops over `axes`, then `zipped`, then the `table`."""
        prod = [dict(zip(self.axes, combo, strict=True)) for combo in itertools.product(*self.axes.values())]
        n_zip = len(next(iter(self.zipped.values()))) if self.zipped else 1
        zipped = [{k: v[i] for k, v in self.zipped.items()} for i in range(n_zip)]
        explicit = self.table or [{}]
        return [{**a, **z, **p} for a in prod for z in zipped for p in explicit]

    def to_dict(self) -> dict:
        return {"axes": dict(self.axes), "zipped": dict(self.zipped), "table": list(self.table)}

    @classmethod
    def from_dict(cls, d: dict) -> "Grid":
        return cls(d.get("axes", {}), d.get("zipped", {}), d.get("table", []))
