"""Registries: the stages of one kind by name, read-only, all in one style.

A :class:`Registry` maps a name to a factory (a class, a ``functools.partial`` or a
function) or, for scenarios, to a ready object. ``build`` makes a stage by name; an
unknown name or keyword is a ValueError that names the kind and lists the known names.
``papf list`` prints every registry.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from functools import lru_cache
from types import MappingProxyType


class Registry(Mapping):
    """A read-only mapping name → factory (or object) of one ``kind`` of stage."""

    def __init__(self, kind: str, entries: Mapping, *, sort_known: bool = False):
        self.kind = kind
        self._entries = MappingProxyType(dict(entries))
        self._sort_known = sort_known  # an error lists the names sorted (else as registered)

    def __getitem__(self, name):
        return self._entries[name]

    def __iter__(self):
        return iter(self._entries)

    def __len__(self):
        return len(self._entries)

    def __repr__(self):
        return f"Registry({self.kind!r}, {list(self._entries)})"

    def __or__(self, other: Mapping) -> Registry:
        return Registry(self.kind, {**self._entries, **other}, sort_known=self._sort_known)

    def lookup(self, name: str):
        """The entry ``name``; a ValueError listing the known names if there is none."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            known = sorted(self._entries) if self._sort_known else list(self._entries)
            raise ValueError(f"unknown {self.kind} {name!r}; known: {', '.join(known)}") from None

    def build(self, name: str, **params):
        """The stage ``name`` built with ``params``."""
        factory = self.lookup(name)
        try:
            return factory(**params)
        except TypeError as err:
            raise ValueError(f"{self.kind} {name!r}: {err}") from None

    def parameters(self, name: str) -> dict[str, inspect.Parameter]:
        """The keyword parameters ``build(name, ...)`` accepts (:func:`keyword_parameters`)."""
        return keyword_parameters(self.lookup(name))


def keyword_parameters(factory) -> dict[str, inspect.Parameter]:
    """The keyword parameters of a stage factory, from its signature (a partial's own
    keywords keep their value as the default): any callable, not only a dataclass.
    A factory's signature is read once (every run of a grid builds its stages)."""
    try:
        return dict(_keyword_parameters(factory))
    except TypeError:  # an unhashable callable
        return dict(_read_keyword_parameters(factory))


def _read_keyword_parameters(factory) -> tuple:
    return tuple((p.name, p) for p in inspect.signature(factory).parameters.values()
                 if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))


_keyword_parameters = lru_cache(maxsize=1024)(_read_keyword_parameters)
