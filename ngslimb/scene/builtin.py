"""The built-in scenes (the paper's two cases, SPEC §4.1, §4.2, and ngslimb's own), and a scene from any spec.
"""

from __future__ import annotations

import copy
from pathlib import Path

from ..errors import ParameterError
from ..registry import did_you_mean
from .scene import Scene

__all__ = ["BUILTIN", "DESCRIPTIONS", "load", "as_scene"]


BUILTIN = {
    # The paper's two cases pin the paper's method (numerics.preset): they reproduce its runs whatever the
    # default numerics become. SPEC §4.1: the expanding semicircle, the paper's run.
    "semicircle": dict(
        shape={"kind": "semicircle", "M": 32, "R0": 1.0},
        physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
        numerics={"preset": "paper", "dt": 5e-3, "t_end": 0.5, "n_axis": 20},
    ),
    # SPEC §4.2: the non-convex bud, 48 points, the documented reading.
    "three-bumps": dict(
        shape={"kind": "three-bumps", "M": 48, "reading": "out-in-out"},
        physics={"mu": 1.0, "S": 2.0, "gamma": 0.5},
        numerics={"preset": "paper", "dt": 1e-4, "t_end": 0.18, "n_axis": 20},
    ),
    # Beyond the paper (its §2 biology): growth concentrated near the distal tip (1, 0)
    # and a surface tension weaker there (the epithelium under the AER), so the bud
    # elongates along x instead of swelling like the uniform semicircle.
    "tip-growth": dict(
        shape={"kind": "semicircle", "M": 48, "R0": 1.0},
        physics={
            "mu": 1.0,
            "S": "0.4 + 4*exp(-((x-1)**2 + y**2)/0.15)",
            "gamma": "1 - 0.6*exp(-((s-0.5)/0.15)**2)",
        },
        numerics={"dt": 2e-3, "t_end": 0.4, "n_axis": 20},
    ),
    # A bud of revolution (ngslimb.model.symmetry): the hemisphere grows by uniform dilation,
    # R0 e^{St/3} (the semicircle's R0 e^{St/2} with a volume source; ngslimb.verify.revolution).
    "hemisphere": dict(
        shape={"kind": "semicircle", "M": 32, "R0": 1.0, "symmetry": "axisymmetric"},
        physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
        numerics={"dt": 5e-3, "t_end": 0.5, "n_axis": 20},
    ),
    # tip-growth as a bud of revolution: the growth near the tip (1, 0) and the weaker skin
    # there, on the hemisphere. Δt half the planar one's: MINI leaves a small ripple at the tip
    # (on the axis, where the weight r vanishes), which the wave guard reads as growing at
    # 2e-3 (docs/results/axisymmetric.md).
    "tip-growth-3d": dict(
        shape={"kind": "semicircle", "M": 48, "R0": 1.0, "symmetry": "axisymmetric"},
        physics={
            "mu": 1.0,
            "S": "0.4 + 4*exp(-((x-1)**2 + y**2)/0.15)",
            "gamma": "1 - 0.6*exp(-((s-0.5)/0.15)**2)",
        },
        numerics={"dt": 1e-3, "t_end": 0.4, "n_axis": 20},
    ),
    # A bud in three dimensions (shape.symmetry = "none", ngslimb.simulation.surface_scene): the
    # hemisphere turned into a triangulated skin, a slack patch of skin off the axis (at y = 0.5),
    # so that the bud leans: the paper's §6 question of a surface tension that is not uniform.
    "lopsided-3d": dict(
        shape={"kind": "semicircle", "M": 16, "R0": 1.0, "symmetry": "none"},
        physics={"mu": 1.0, "S": 1.0, "gamma": "1 - 0.6*exp(-((y - 0.5)**2 + z**2)/0.1)"},
        numerics={"dt": 0.02, "t_end": 0.2, "skin": "paper"},
    ),
    # Fields (ngslimb.fem.fields): an FGF-like signal fed through the skin at the tip (the AER,
    # a band around s = 0.5), diffusing and decaying (length sqrt(D/decay) ≈ 0.55), and
    # growth that saturates with it. Against uniform growth of the same total, the bud
    # elongates (tip height / width 0.657 at t = 1, against 0.5).
    "aer-outgrowth": dict(
        shape={"kind": "semicircle", "M": 32, "R0": 1.0},
        physics={"mu": 1.0, "S": "0.5 + 1.5*fgf/(0.2 + fgf)", "gamma": 1.0},
        numerics={"dt": 5e-3, "t_end": 1.0, "n_axis": 20},
        fields={"fgf": {"D": 0.3, "decay": 1.0, "gamma1": {"flux": "2*exp(-((s-0.5)/0.15)**2)"}}},
    ),
    # The AER's growth with a condensation: a rod of tissue 20 times stiffer along the
    # bud's axis (a material field: it moves with the tissue, without diffusing).
    "condensation": dict(
        shape={"kind": "semicircle", "M": 32, "R0": 1.0},
        physics={"mu": "1 + 19*cartilage", "S": "0.5 + 1.5*fgf/(0.2 + fgf)", "gamma": 1.0},
        numerics={"dt": 5e-3, "t_end": 1.0, "n_axis": 20},
        fields={"fgf": {"D": 0.3, "decay": 1.0, "gamma1": {"flux": "2*exp(-((s-0.5)/0.15)**2)"}},
                "cartilage": {"initial": "exp(-(y**2/0.02 + (x-0.3)**2/0.05))", "form": "material"}},
    ),
}


DESCRIPTIONS = {
    "semicircle": "the expanding semicircle with its exact solution (paper §4.1: M = 32, dt = 0.005, 100 steps)",
    "three-bumps": "the paper's non-convex bud (48 points, S = 2, gamma = 0.5, 1800 steps of 1e-4)",
    "tip-growth": "growth concentrated at the tip and a weaker skin there (the AER), from a half disc",
    "hemisphere": "a hemisphere growing as a bud of revolution (R0 e^{St/3}: a volume source), M = 32, 100 steps",
    "tip-growth-3d": "tip-growth as a bud of revolution: growth and a weaker skin at the tip of a hemisphere",
    "lopsided-3d": "a hemisphere in three dimensions with a slack patch of skin off its axis: the bud leans",
    "aer-outgrowth": "an FGF-like field fed at the tip drives the growth S (fields: fgf)",
    "condensation": "the AER's growth and a stiff rod of cartilage carried by the tissue (fields: fgf, cartilage)",
}


def load(name: str) -> Scene:
    """A built-in scene by name (see ``BUILTIN``)."""
    try:
        spec = BUILTIN[name]
    except KeyError:
        raise ParameterError(f"unknown scene {name!r}{did_you_mean(name, BUILTIN)}; built-in scenes: "
                             f"{', '.join(sorted(BUILTIN))} (or a scene file .toml)") from None
    return Scene(name=name, **copy.deepcopy(spec))


def as_scene(spec):
    """A Scene from a Scene, a built-in scene's name, or a scene file (``*.toml`` or any existing file)."""
    if isinstance(spec, Scene):
        return spec
    if isinstance(spec, Path) or str(spec).endswith(".toml") or Path(str(spec)).is_file():
        return Scene.from_toml(spec)
    return load(spec)
