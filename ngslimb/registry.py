"""Registries of options: a name in a scene, a small object in a run.

Every numerics axis of a run (element, geometry, mesher, κ source, surface tension,
integrator, point manager, linear solver, boundary representation) is a
:class:`Registry`: a mapping from the names a scene uses to the objects that do the
work. A new option is a new entry; nothing else changes. Looking a name up checks
it and says, for a misspelt one, which name was meant. This module imports neither
NGSolve nor numpy.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator, Mapping

from .errors import ParameterError

__all__ = ["Registry", "did_you_mean"]


def did_you_mean(word: str, known) -> str:
    """`` (did you mean 'x'?)`` for the closest of `known` to `word`, or ``""``."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


class Registry(Mapping):
    """Named entries of one option axis.

    Parameters
    ----------
    key : str
        The scene key whose values are the names (``"numerics.element"``); it opens
        every error message.
    entries : iterable, optional
        Entries with a ``name`` attribute, registered in order.

    Examples
    --------
    >>> ELEMENTS = Registry("numerics.element")
    >>> @ELEMENTS.register
    ... class Mini: name = "mini"
    >>> ELEMENTS.lookup("mni")  # doctest: +SKIP
    ParameterError: numerics.element must be one of ['mini'], got 'mni' (did you mean 'mini'?)
    """

    def __init__(self, key: str, entries=()):
        self.key = key
        self._entries: dict[str, object] = {}
        for entry in entries:
            self.register(entry)

    def register(self, entry, name: str | None = None):
        """Add `entry` under `name` (default ``entry.name``); returns the entry, so it works as a decorator."""
        name = getattr(entry, "name", None) if name is None else name
        if not isinstance(name, str) or not name:
            raise TypeError(f"a registry entry needs a name, got {entry!r}")
        if name in self._entries:
            raise ValueError(f"{self.key}: {name!r} is registered already")
        self._entries[name] = entry
        return entry

    def lookup(self, name):
        """The entry called `name`; ParameterError naming the key, the choices and the closest one."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise ParameterError(
                f"{self.key} must be one of {sorted(self._entries)}, got {name!r}" + did_you_mean(name, self._entries)
            ) from None

    def __getitem__(self, name):
        return self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.key!r}, {sorted(self._entries)})"
