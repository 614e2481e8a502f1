"""Scenes: the keys, their meanings, the scene files (TOML) and the built-in scenes.

A scene composes its run's parts (its numerics, Γ1(0), physics and fields).
"""

from .builtin import BUILTIN, DESCRIPTIONS, as_scene, load
from .scene import Scene
from .schema import parse_value

__all__ = ["Scene", "BUILTIN", "DESCRIPTIONS", "load", "as_scene", "parse_value"]
