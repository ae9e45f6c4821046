"""Dotted key paths into a scenario mapping: ``params.m1``, ``initial_state[3]``, ``reference.steps[0].x``.

A path is a chain of mapping keys joined by ``.`` with list indexes in brackets (``a.b[2].c``); a
purely numeric segment (``noise_std.0``) is an index too. Paths are generic: any key a scenario has,
including keys added to scenarios later, can be addressed without a change here.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping, MutableMapping
from typing import Any

from uavrig.errors import InputError

_KEY = r"[^.\[\]\s]+"
_FULL = re.compile(rf"{_KEY}(?:\.{_KEY}|\[-?\d+\])*")
_TOKEN = re.compile(rf"\.?({_KEY})|\[(-?\d+)\]")


class PathError(InputError, ValueError):
    """A path is malformed or does not fit the mapping it is applied to (the message says why)."""


def parse_path(path: str) -> tuple[str | int, ...]:
    """The segments of ``path``: strings for keys, ints for list indexes.

    Raises:
        PathError: an empty path, an empty segment (``a..b``) or stray brackets.

    """
    text = path.strip() if isinstance(path, str) else ""
    if not text:
        raise PathError("expected a key path like params.m1 or initial_state[3], got an empty one")
    if not _FULL.fullmatch(text):
        raise PathError(f"malformed key path {path!r} (expected keys joined by '.', list indexes as [i])")
    out: list[str | int] = []
    for m in _TOKEN.finditer(text):
        key, index = m.group(1), m.group(2)
        out.append(int(index) if index is not None else (int(key) if key.isdigit() else key))
    return tuple(out)


def format_path(segments: tuple[str | int, ...]) -> str:
    """The text of a path (inverse of :func:`parse_path`)."""
    text = ""
    for s in segments:
        text += f"[{s}]" if isinstance(s, int) else (f".{s}" if text else s)
    return text


def get_path(data: Any, path: str) -> Any:
    """The value at ``path`` in ``data``.

    Raises:
        PathError: a key that is not there or an index out of range.

    """
    node = data
    done: list[str | int] = []
    for seg in parse_path(path):
        node = _child(node, seg, done, create=False)
        done.append(seg)
    return node


def set_path(data: MutableMapping[str, Any], path: str, value: Any) -> None:
    """Set ``value`` at ``path`` in ``data`` in place; missing mappings on the way are created.

    Raises:
        PathError: a key addresses into something that is not a mapping or a list (or a list by
            name), or an index is out of range.

    """
    segs = parse_path(path)
    node: Any = data
    done: list[str | int] = []
    for seg in segs[:-1]:
        node = _child(node, seg, done, create=True)
        done.append(seg)
    last = segs[-1]
    _check_container(node, last, done)
    if isinstance(last, int):
        if not -len(node) <= last < len(node):
            raise PathError(f"{format_path(tuple(done)) or 'the scenario'} has {len(node)} entries; "
                            f"index {last} is out of range")
    node[last] = value


def with_values(base: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``base`` with each ``path: value`` of ``values`` set (in order)."""
    out = copy.deepcopy(dict(base))
    for path, value in values.items():
        set_path(out, path, value)
    return out


def _check_container(node: Any, seg: str | int, done: list[str | int]) -> None:
    where = format_path(tuple(done)) or "the scenario"
    if isinstance(seg, int):
        if not isinstance(node, list):
            raise PathError(f"{where} is {_kind(node)}, not a list: index [{seg}] does not apply")
    elif not isinstance(node, MutableMapping):
        if isinstance(node, list):
            raise PathError(f"{where} is a list in the base scenario: address its entries by index "
                            f"({format_path((*done, 0))}, ...), or give it as a mapping in 'set'")
        raise PathError(f"{where} is {_kind(node)}, not a mapping: key '{seg}' does not apply")


def _child(node: Any, seg: str | int, done: list[str | int], *, create: bool) -> Any:
    _check_container(node, seg, done)
    if isinstance(seg, int):
        if not -len(node) <= seg < len(node):
            raise PathError(f"{format_path(tuple(done))} has {len(node)} entries; index {seg} is out of range")
        return node[seg]
    if seg not in node:
        if not create:
            raise PathError(f"{format_path((*done, seg))} is not in the scenario")
        node[seg] = {}
    return node[seg]


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, (int, float, bool)):
        return f"a value ({value!r})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    return type(value).__name__


__all__ = ["PathError", "parse_path", "format_path", "get_path", "set_path", "with_values"]
