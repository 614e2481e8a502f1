"""The option axes of a run as data: every combination, and pairwise covering arrays.

:func:`option_axes` lists, for every numerics axis, the scene values its registry
holds (so a new entry is on the list the day it is registered); :func:`valid`
composes a combination without building anything; :func:`pairwise` picks a small set
of combinations in which every pair of values of any two axes appears together, among
the combinations that can run. The option-matrix test and
``benchmarks/option_matrix.py`` use them. No NGSolve.
"""

from __future__ import annotations

import itertools

from ..curve.curvature import CURVES
from ..curve.redistribute import POINTS
from ..errors import ParameterError
from ..fem.element import ELEMENTS
from ..fem.inverse import SOLVERS
from ..fem.kappa_at import KAPPA
from ..fem.surface_tension import TENSION
from ..mesh.mesh_size import MESH_SIZES
from ..mesh.remesh import MESHERS
from ..stepping.integrator import INTEGRATORS
from ..stepping.motion import MOTIONS
from .numerics import compose

__all__ = ["option_axes", "as_values", "combinations", "valid", "pairwise"]


def option_axes() -> dict[str, list]:
    """``{scene keys: values}`` for every numerics axis, from the registries.

    The element and its order are one axis (``("numerics.element", "numerics.order")``
    with pairs as values); every other axis is one key.
    """

    return {
        ("numerics.element", "numerics.order"): [(name, k) for name, el in ELEMENTS.items() for k in el.orders],
        "numerics.curved": [False, True],
        "numerics.curvature": list(CURVES),
        "numerics.kappa_at": list(KAPPA),
        "numerics.integrator": list(INTEGRATORS),
        "numerics.surface_tension": list(TENSION),
        "numerics.remesh": list(MESHERS),
        "numerics.mesh_size": list(MESH_SIZES),
        "numerics.redistribute": list(POINTS),
        "numerics.motion": list(MOTIONS),
        "numerics.inverse": list(SOLVERS),
    }


def as_values(axes: dict, combo: tuple) -> dict:
    """``{"section.key": value}`` of one combination (a tuple of value indices)."""
    out = {}
    for (key, values), i in zip(axes.items(), combo, strict=True):
        if isinstance(key, tuple):
            out.update(zip(key, values[i], strict=True))
        else:
            out[key] = values[i]
    return out


def combinations(axes: dict) -> list[tuple]:
    """Every combination, as tuples of value indices, in product order."""
    return list(itertools.product(*(range(len(v)) for v in axes.values())))


def valid(scene, values: dict) -> str | None:
    """None if the scene with these values composes, else the one-line reason it is refused.

    Values of numerics keys only (as the option axes hold) go straight to the scene's
    composition, without a new Scene (0.02 ms instead of 0.1 ms: the full product has
    tens of thousands of combinations); anything else makes the new scene.
    """
    try:
        if all(k.startswith("numerics.") for k in values):
            n = dict(scene.numerics)
            n.update({k.partition(".")[2]: v for k, v in values.items()})
            unknown = set(n) - set(scene.numerics)
            if unknown:
                scene.with_values(values)  # names the key
            compose(n, gamma_uses_s=scene.physics_info.gamma_uses_s, symmetry=scene.shape["symmetry"])
        else:
            scene.with_values(values)
    except ParameterError as exc:
        return str(exc)
    return None


def pairwise(axes: dict, candidates: list[tuple]) -> list[tuple]:
    """A greedy pairwise covering array drawn from `candidates`.

    Every pair of values of two axes that occurs together in some candidate occurs in
    some row; of the candidates, the one covering most uncovered pairs is taken
    first (the first in order on a tie).
    """

    def pairs(c):
        return {(a, c[a], b, c[b]) for a, b in itertools.combinations(range(len(c)), 2)}

    covers = [pairs(c) for c in candidates]
    uncovered = set().union(*covers) if covers else set()
    rows = []
    while uncovered:
        k = max(range(len(candidates)), key=lambda j: len(covers[j] & uncovered))
        rows.append(candidates[k])
        uncovered -= covers[k]
    return rows
