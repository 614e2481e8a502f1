"""The ``[fields.NAME]`` tables of a scene: named concentrations c_k on Ω(t), checked without NGSolve.

Each species obeys, in conservative form on the moving domain,

    ∂c/∂t + ∇·(c v) = ∇·(D ∇c) − λ c + P     in Ω(t),

with v the tissue velocity of the Stokes solve (6)–(12). A table gives

- ``D`` (diffusivity ≥ 0), ``decay`` (λ) and ``production`` (P): numbers or formulas in
  ``x, y, t`` and the names of the fields (reactions between species);
- ``initial``: c(x, y, 0), a number or a formula in ``x, y``;
- ``form``: "conservative" (default, the equation above: a concentration, diluted where
  the tissue grows) or "material" (∂c/∂t + v·∇c = ∇·(D ∇c) − λ c + P: a property of the
  tissue, such as the stiffness label of a condensation, kept along the paths of v);
- ``gamma1`` and ``gamma2``: the condition on the skin Γ1 and on the axis Γ2, an inline
  table ``{flux = ...}`` (the influx D ∂c/∂ν, default ``{flux = 0}``) or ``{value = ...}``
  (c itself), a number or a formula in ``x, y, t, s`` (s: normalised arc length along Γ1,
  0 at A0, 1 at AM; a band at the tip is ``"2*exp(-((s-0.5)/0.1)**2)"``).

:func:`check_fields` turns the tables into :class:`FieldSpec` records and reports bad
input as a ParameterError naming the key (``fields.fgf.D must be >= 0``). This module
imports no NGSolve.
"""

from __future__ import annotations

import keyword
import math
from dataclasses import dataclass
from types import MappingProxyType

from ..errors import ParameterError
from ..registry import did_you_mean
from .expressions import FUNCTIONS, check_formula

__all__ = ["FieldSpec", "Condition", "check_fields", "check_name", "normalised", "FIELD_KEYS", "CONDITIONS", "FORMS",
           "RESERVED"]

#: Names a field may not take: the variables of formulas and the constants.
RESERVED = frozenset({"x", "y", "z", "t", "s", "pi", "e"})

#: Kinds of a boundary condition, as the key of its inline table.
CONDITIONS = ("flux", "value")

#: Key -> default of a ``[fields.NAME]`` table.
FIELD_KEYS = {"D": 0.0, "decay": 0.0, "production": 0.0, "initial": 0.0, "form": "conservative",
              "gamma1": {"flux": 0.0}, "gamma2": {"flux": 0.0}}

#: The forms of the transport (``form``).
FORMS = ("conservative", "material")


@dataclass(frozen=True)
class Condition:
    """A boundary condition of one species on Γ1 or Γ2: ``kind`` "flux" (influx D ∂c/∂ν) or "value"."""

    kind: str
    data: object  # a float or a formula in x, y, t, s

    @property
    def is_value(self) -> bool:
        return self.kind == "value"


@dataclass(frozen=True)
class FieldSpec:
    """One species c_k: its coefficients (floats or formulas), initial value and boundary conditions."""

    name: str
    D: object = 0.0
    decay: object = 0.0
    production: object = 0.0
    initial: object = 0.0
    gamma1: Condition = Condition("flux", 0.0)
    gamma2: Condition = Condition("flux", 0.0)
    form: str = "conservative"

    @property
    def conservative(self) -> bool:
        """True for the conservative form (∫ c is what the transport keeps), False for a material property."""
        return self.form == "conservative"


def _datum(key: str, value, variables: tuple, nonnegative: bool = False):
    """(value, names used): a float, or a checked formula's text (a formula is checked for syntax and
    names; its sign is not known before it is evaluated). ParameterError naming `key`."""

    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(f"{key}: expected a number or a formula, got {value!r}")
    if isinstance(value, str):
        formula = check_formula(value, variables, name=key)
        if not formula.is_constant:
            return formula.text, formula.names_used
        value = formula.value
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{key} must be finite, got {value!r}")
    if nonnegative and value < 0:
        raise ParameterError(f"{key} must be >= 0, got {value!r}")
    return value, frozenset()


def _condition(key: str, value, variables: tuple) -> Condition:
    if not isinstance(value, dict) or len(value) != 1:
        raise ParameterError(f"{key}: expected one condition, {{flux = ...}} or {{value = ...}}, got {value!r}")
    (kind, data), = value.items()
    if kind not in CONDITIONS:
        raise ParameterError(f"{key}: unknown condition {kind!r} (known: flux, value)" + did_you_mean(kind, CONDITIONS))
    data, _ = _datum(f"{key}.{kind}", data, variables)
    return Condition(kind, data)


def check_name(name) -> str:
    """A valid field name, or ParameterError: an identifier that is no variable, constant or function."""

    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        raise ParameterError(f"fields.{name}: a field name must be an identifier, got {name!r}")
    if name in RESERVED or name in FUNCTIONS:
        raise ParameterError(f"fields.{name}: the name {name!r} is taken (x, y, t, s, pi, e and the functions "
                             "of formulas cannot name a field)")
    return name


def check_fields(tables) -> tuple[FieldSpec, ...]:
    """The species of a scene's ``[fields]`` section, in the order given.

    Parameters
    ----------
    tables : mapping
        ``{name: {key: value}}`` as read from ``[fields.NAME]`` tables.

    Returns
    -------
    tuple of FieldSpec

    Raises
    ------
    ParameterError
        Naming ``fields.NAME.KEY``: an unknown key, a negative D, a formula that does
        not compile or reads an unknown name, a field named like a variable.
    """
    if not isinstance(tables, dict):
        raise ParameterError(f"fields: expected tables [fields.NAME], got {tables!r}")
    names = tuple(check_name(n) for n in tables)
    inner = ("x", "y", "t") + names
    specs = []
    for name, table in tables.items():
        if not isinstance(table, dict):
            raise ParameterError(f"fields.{name}: expected a table [fields.{name}], got {table!r}")
        unknown = set(table) - set(FIELD_KEYS)
        if unknown:
            key = sorted(unknown)[0]
            raise ParameterError(f"unknown key fields.{name}.{key}" + did_you_mean(key, FIELD_KEYS))
        get = {**FIELD_KEYS, **table}
        key = f"fields.{name}"
        D, _ = _datum(f"{key}.D", get["D"], inner, nonnegative=True)
        decay, _ = _datum(f"{key}.decay", get["decay"], inner)
        production, _ = _datum(f"{key}.production", get["production"], inner)
        initial, _ = _datum(f"{key}.initial", get["initial"], ("x", "y"))
        if get["form"] not in FORMS:
            raise ParameterError(f"{key}.form must be one of {', '.join(FORMS)}, got {get['form']!r}"
                                 + did_you_mean(get["form"], FORMS))
        spec = FieldSpec(name, D, decay, production, initial,
                         _condition(f"{key}.gamma1", get["gamma1"], ("x", "y", "t", "s")),
                         _condition(f"{key}.gamma2", get["gamma2"], ("x", "y", "t", "s")), get["form"])
        specs.append(spec)
    return tuple(specs)


def normalised(tables) -> MappingProxyType:
    """The tables with every key filled in (what a scene keeps and writes back)."""
    out = {}
    for name, table in tables.items():
        full = {**FIELD_KEYS, **table}
        out[name] = {k: (dict(v) if isinstance(v, dict) else (float(v) if isinstance(v, int) and not isinstance(v, bool)
                                                                else v))
                     for k, v in full.items()}
    return MappingProxyType(out)
