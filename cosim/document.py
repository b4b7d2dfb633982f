"""A scenario document: the mappings and lists of a scenario, each value remembering where it was written.

The YAML loader (``cosim.scenario``) makes one from a file, the SSP importer (``cosim.ssp``) from an
SSD, :func:`located` from plain Python data (a dict built in a script, a study's case); the one builder,
``cosim.scenario.build``, turns any of them into a checked :class:`cosim.spec.Scenario`, and its
messages name the place each value came from.
"""
from __future__ import annotations

from dataclasses import dataclass

from . import units
from .errors import ScenarioError, did_you_mean
from .spec import Location


class Map(dict):
    """A mapping that remembers where each key and value was written."""

    def __init__(self, loc: Location):
        super().__init__()
        self.loc = loc
        self.keyloc = {}
        self.valloc = {}

    def put(self, key, value, kloc, vloc):
        self[key] = value
        self.keyloc[key] = kloc
        self.valloc[key] = vloc

    def kloc(self, key) -> Location:
        return self.keyloc.get(key, self.loc)

    def vloc(self, key) -> Location:
        return self.valloc.get(key, self.loc)


class Seq(list):
    """A sequence that remembers where each item was written."""

    def __init__(self, loc: Location, items=(), locs=()):
        super().__init__(items)
        self.loc = loc
        self.locs = list(locs)

    def iloc(self, i) -> Location:
        return self.locs[i] if i < len(self.locs) else self.loc


@dataclass
class ConnectionEntry:
    """A connection as written: ``a`` first (key or left side), ``b`` second."""

    a: object
    b: object
    loc: Location


def located(value, loc: Location):
    """Plain Python data (dicts, lists, tuples, scalars) as a document, every value at ``loc``; a document
    is returned as it is."""
    if isinstance(value, (Map, Seq, ConnectionEntry)):
        return value
    if isinstance(value, dict):
        out = Map(loc)
        for key, item in value.items():
            out.put(key, located(item, loc), loc, loc)
        return out
    if isinstance(value, (list, tuple)):
        return Seq(loc, [located(item, loc) for item in value], [loc] * len(value))
    return value


# --------------------------------------------------------------------------- checks of a document's shape
def check_keys(m: Map, allowed, what: str) -> None:
    """Refuse a key of ``m`` not in ``allowed``, naming it, its place and the nearest allowed key."""
    for key in m:
        if key not in allowed:
            raise ScenarioError(f"unknown key '{key}' in {what}{did_you_mean(key, allowed)} "
                                f"(allowed: {', '.join(allowed)})", m.kloc(key))


def need_map(value, loc, what) -> Map:
    """``value`` if it is a mapping, else a located error naming ``what``."""
    if not isinstance(value, Map):
        raise ScenarioError(f"{what} must be a mapping (key: value), not {kind_of(value)}", loc)
    return value


def need_seq(value, loc, what) -> Seq:
    """``value`` if it is a list, else a located error naming ``what``."""
    if not isinstance(value, Seq):
        raise ScenarioError(f"{what} must be a list, not {kind_of(value)}", loc)
    return value


def kind_of(value) -> str:
    """What ``value`` is, for a message: a mapping, a list, empty, or the value itself (shortened)."""
    if isinstance(value, Map):
        return "a mapping"
    if isinstance(value, Seq):
        return "a list"
    if value is None:
        return "empty"
    return units.short(value)
