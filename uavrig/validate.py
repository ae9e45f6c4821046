"""One small validation toolkit for everything a user writes: parameter files, scenarios, controller settings.

Every problem is reported on one line that names where it is (the source file or owner, the key
path) and what was expected, for example::

    scenarios/x.yaml: reference.steps[1].x: expected a finite number > -1 and < 1 (m, inside the travel), got 1.5
    nmpc: setting 'N': expected an integer >= 1, got a boolean (True)

The pieces
----------
**Specs** describe one value and check it: ``spec.check(value, path)`` returns the value in its
canonical form (``float`` for a number, ``tuple`` for a sequence, ...) or raises :class:`BadValueError`.

* ``Number(lo=None, hi=None, *, lo_open=False, hi_open=False, what="")``: a finite real number;
  booleans are refused (YAML's ``true`` is not 1). ``what`` (units, meaning) is added in brackets.
  ``expect=`` replaces the whole expectation text ("a positive value"), ``type_expect=`` the text
  used when the value is not a number at all.
* ``Integer(lo=None, hi=None, *, what="")``: an ``int`` (or numpy integer); booleans and floats refused.
* ``Boolean()``, ``String()``, ``Choice(options)``.
* ``ListOf(item, length=None, *, min_length=0, what="")``: a list (not a string) checked item by
  item; problems name the index (``Q[3]``).
* ``MappingOf(fields, *, required=())``: a mapping with known keys, each checked by its spec;
  unknown keys are named with the known ones; returns a dict.
* ``Nullable(spec)``: ``None`` or what ``spec`` accepts. ``AnyValue()``: anything.
* Your own: subclass :class:`Spec` and implement ``check(value, path)``; raise
  ``BadValueError(path, "expected ..., got ...")``. :func:`describe` words a value for the "got" part.

**A Checker** collects every problem of one document so that they are all reported at once::

    c = Checker("scenarios/x.yaml")                    # where="{path}: " (the default)
    top = c.mapping(data, "", required=("duration",), optional=("seed",))
    duration = c.get(top, "duration", "", Number(lo=0, lo_open=True, what="s"))   # None after a problem
    seed = c.get(top, "seed", "", Integer(lo=0), default=0)
    c.raise_if_any(ScenarioError)                      # one line: the first problem, then the others

``where`` formats the location: ``"{path}: "`` gives ``file: a.b: expected ...``;
``"setting '{path}': "`` gives ``owner: setting 'a': expected ...``.

**Settings dataclasses** declare each field's spec once, in the field's metadata, with
:func:`setting`; the accepted keys are the field names::

    @dataclass(frozen=True, kw_only=True)
    class MySettings:
        N: int = setting(30, Integer(lo=1), doc="horizon")
        gamma: float = setting(20.0, Number(lo=0, lo_open=True))
        poles: tuple = setting(spec=ListOf(Number(), length=4))   # no default: required

        def __post_init__(self) -> None:
            check_fields(self, owner="mine")                 # checks and canonicalizes every field

    cfg = settings_from(MySettings, {"N": 8}, owner="mine")  # unknown/missing keys named
    setting_names(MySettings)                                # ("N", "gamma", "poles")

Both raise :class:`SettingsError` (a ``ValueError``) whose message is one line, as the command line
prints every bad input: the first problem, then "(and N more problems: ...)" with each of the others.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Iterable
from collections.abc import Mapping as _MappingABC
from collections.abc import Sequence as _SequenceABC
from pathlib import Path
from typing import Any as _AnyT

from uavrig.errors import InputError
from uavrig.resources import builtin_or_path, display_path

__all__ = [
    "MISSING", "AnyValue", "Boolean", "Checker", "Choice", "Integer", "BadValueError", "MappingOf", "Number",
    "Nullable", "ListOf", "SettingsError", "Spec", "String", "ValidationError", "check_fields", "describe", "join_path",
    "named_numbers", "one_line", "range_text", "refuse_unknown", "setting", "setting_names", "settings_from", "spec_of",
]

#: Marks "no value given" (a missing key, a required setting).
MISSING: _AnyT = dataclasses.MISSING

_SPEC_KEY = "uavrig.validate.spec"
_DOC_KEY = "uavrig.validate.doc"


class BadValueError(InputError, ValueError):
    """One bad value: ``path`` (the key path, "" for the value itself) and ``message`` ("expected X, got Y")."""

    def __init__(self, path: str, message: str) -> None:
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path
        self.message = message


class ValidationError(InputError, ValueError):
    """Several problems at once; ``problems`` holds one line each, the message is :func:`one_line` of them
    (``sep``: joined with it instead).
    """

    def __init__(self, problems: Iterable[str] | str, sep: str | None = None) -> None:
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__(one_line(self.problems) if sep is None else sep.join(self.problems))


class SettingsError(ValidationError):
    """Bad controller or solver settings (one line: the first problem, then how many more and which)."""

    def __init__(self, problems: Iterable[str] | str) -> None:
        super().__init__(problems)


def one_line(problems: _SequenceABC[str], source: str | None = None) -> str:
    """Problems as one line: the first in full, then how many more and each of them.

    Every key path stays in the message::

        x.yaml: duration: expected ..., got -1 (and 2 more problems: seed: expected ...; params: key 'm1' ...)

    ``source`` (default: the part before the first ": " when every problem starts with it) is left out
    of the further problems, since the first one names it.
    """
    items = [" ".join(str(p).split()) for p in problems if str(p).strip()]  # each one line, too
    if len(items) <= 1:
        return items[0] if items else ""
    if source is None:
        head = items[0].split(": ", 1)[0]
        source = head if ": " in items[0] and all(p.startswith(head + ": ") for p in items) else ""
    prefix = f"{source}: " if source else ""
    rest = [p.removeprefix(prefix) for p in items[1:]]
    noun = "problem" if len(rest) == 1 else "problems"
    return f"{items[0]} (and {len(rest)} more {noun}: {'; '.join(rest)})"


def describe(value: _AnyT) -> str:
    """A value as the "got ..." part of a message: ``a boolean (True)``, ``a string 'x'``, ``a list of 3``."""
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if value is None:
        return "nothing (null)"
    if isinstance(value, _MappingABC):
        return "a mapping"
    if isinstance(value, str):
        return f"a string {value!r}"
    if isinstance(value, _SequenceABC):
        return f"a list of {len(value)}"
    return f"{type(value).__name__} {value!r}"


def join_path(path: str, key: str | int) -> str:
    """``a.b`` + key -> ``a.b.key``; + index -> ``a.b[3]``; "" + key -> ``key``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def range_text(
    lo: float | None = None, hi: float | None = None, lo_open: bool = False, hi_open: bool = False, what: str = "",
    *, base: str = "a finite number",
) -> str:
    """``a finite number > 0 and <= 1 (what)``: the expectation text of a range."""
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    text = base + (" " + " and ".join(parts) if parts else "")
    return f"{text} ({what})" if what else text


class Spec:
    """What one value must be. Subclasses implement :meth:`check`; :attr:`expect` words the expectation."""

    expect: str = "a value"

    def check(self, value: _AnyT, path: str = "") -> _AnyT:
        """The value in canonical form, or :class:`BadValueError` naming ``path``."""
        raise NotImplementedError

    def fail(self, path: str, value: _AnyT, expect: str | None = None) -> BadValueError:
        """The :class:`BadValueError` for ``value`` at ``path`` ("expected <expect>, got <value described>")."""
        return BadValueError(path, f"expected {expect or self.expect}, got {describe(value)}")


class AnyValue(Spec):
    """Anything (the value is returned as is)."""

    expect = "any value"

    def check(self, value: _AnyT, path: str = "") -> _AnyT:
        """``value`` unchanged."""
        return value


def _in_range(v: float, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (v <= lo if lo_open else v < lo):
        return False
    return not (hi is not None and (v >= hi if hi_open else v > hi))


class Number(Spec):
    """A finite real number within [lo, hi] (either end open, either end absent); booleans refused.

    Returns a ``float``. Out-of-range values are quoted as written (``got -2``), values of another
    type are described (``got a string 'fast'``).
    """

    def __init__(
        self, lo: float | None = None, hi: float | None = None, *, lo_open: bool = False, hi_open: bool = False,
        what: str = "", expect: str | None = None, type_expect: str | None = None,
    ) -> None:
        self.lo, self.hi, self.lo_open, self.hi_open, self.what = lo, hi, lo_open, hi_open, what
        self.expect = expect or range_text(lo, hi, lo_open, hi_open, what)
        self.type_expect = type_expect or self.expect

    def below(self, hi: float | None, *, hi_open: bool = True) -> Number:
        """The same spec with an upper bound known only where it is used (the travel, the sample period)."""
        return Number(self.lo, hi, lo_open=self.lo_open, hi_open=hi_open, what=self.what)

    def check(self, value: _AnyT, path: str = "") -> float:
        """``float(value)`` when it is a finite number in range."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) and not _is_np_real(value):
            raise self.fail(path, value, self.type_expect)
        v = float(value)
        if not math.isfinite(v) or not _in_range(v, self.lo, self.hi, self.lo_open, self.hi_open):
            raise BadValueError(path, f"expected {self.expect}, got {_number_text(value)}")
        return v


def _number_text(value: _AnyT) -> str:
    """A number as written back in a message: ``1e+09``, not ``1000000000.0``; otherwise its repr."""
    if isinstance(value, float) and value.is_integer() and abs(value) >= 1e6:
        return f"{value:g}"
    return repr(value)


def _is_np_real(value: _AnyT) -> bool:
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        return False
    return isinstance(value, (np.integer, np.floating))


def _is_int(value: _AnyT) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return True
    try:
        import numpy as np
    except ImportError:  # pragma: no cover
        return False
    return isinstance(value, np.integer)


class Integer(Spec):
    """An integer within [lo, hi]; booleans and floats (even 4.0) refused. Returns an ``int``."""

    def __init__(self, lo: int | None = None, hi: int | None = None, *, what: str = "") -> None:
        self.lo, self.hi = lo, hi
        self.expect = range_text(lo, hi, what=what, base="an integer")

    def check(self, value: _AnyT, path: str = "") -> int:
        """``int(value)`` when it is an integer in range."""
        if not _is_int(value):
            raise self.fail(path, value)
        if not _in_range(int(value), self.lo, self.hi, False, False):
            raise BadValueError(path, f"expected {self.expect}, got {value!r}")
        return int(value)


class Boolean(Spec):
    """``true`` or ``false`` (numbers and strings refused)."""

    expect = "true or false"

    def check(self, value: _AnyT, path: str = "") -> bool:
        """``value`` when it is a bool."""
        if not isinstance(value, bool):
            raise self.fail(path, value)
        return value


class String(Spec):
    """A string (``nonempty=True``: not empty)."""

    def __init__(self, *, nonempty: bool = False) -> None:
        self.nonempty = nonempty
        self.expect = "a non-empty string" if nonempty else "a string"

    def check(self, value: _AnyT, path: str = "") -> str:
        """``value`` when it is a string."""
        if not isinstance(value, str) or (self.nonempty and not value):
            raise self.fail(path, value)
        return value


class Choice(Spec):
    """One of a fixed set of values (compared with ``==``; ``True`` never matches ``1``)."""

    def __init__(self, options: Iterable[_AnyT]) -> None:
        self.options = tuple(options)
        self.expect = f"one of {list(self.options)}"

    def check(self, value: _AnyT, path: str = "") -> _AnyT:
        """``value`` when it is one of the options."""
        for option in self.options:
            if value == option and isinstance(value, bool) == isinstance(option, bool):
                return option
        raise BadValueError(path, f"expected {self.expect}, got {value!r}")


class Nullable(Spec):
    """``None`` (YAML ``null``) or what ``spec`` accepts."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.expect = f"{spec.expect} or null"

    def check(self, value: _AnyT, path: str = "") -> _AnyT:
        """None, or ``spec.check(value)``."""
        return None if value is None else self.spec.check(value, path)


class ListOf(Spec):
    """A list (not a string or a mapping) of items each checked by ``item``; returns a tuple.

    Args:
        item: Spec of every item (``AnyValue()`` for no check).
        length: Required length, or None.
        min_length: Smallest length.
        what: What the list holds, for the message ("{t, x, y} entries").

    """

    def __init__(self, item: Spec | None = None, length: int | None = None, *, min_length: int = 0,
                 what: str = "") -> None:
        self.item = item or AnyValue()
        self.length, self.min_length = length, min_length
        noun = what or (f"items, each {self.item.expect}" if item is not None else "values")
        self.expect = f"a list of {length} {noun}" if length is not None else f"a list of {noun}"

    def check(self, value: _AnyT, path: str = "") -> tuple:
        """The checked items as a tuple; the first bad item is named by its index."""
        if isinstance(value, (str, bytes, _MappingABC)) or not isinstance(value, (_SequenceABC, _np_array_type())):
            raise self.fail(path, value)
        items = list(value)
        if self.length is not None and len(items) != self.length:
            raise BadValueError(path, f"expected {self.expect}, got {len(items)}")
        if len(items) < self.min_length:
            raise BadValueError(path, f"expected at least {self.min_length} entries, got {len(items)}")
        return tuple(self.item.check(v, join_path(path, i)) for i, v in enumerate(items))


def _np_array_type() -> type:
    import numpy as np

    return np.ndarray


class MappingOf(Spec):
    """A mapping whose keys are among ``fields`` (key -> spec); ``required`` keys must be present.

    Returns a dict of the checked values (keys that were not given are left out). Unknown keys are
    named together with the known ones.
    """

    def __init__(self, fields: _MappingABC[str, Spec], *, required: Iterable[str] = ()) -> None:
        self.fields = dict(fields)
        self.required = tuple(required)
        self.expect = f"a mapping with keys among {', '.join(self.fields)}" if self.fields else "a mapping"

    def check(self, value: _AnyT, path: str = "") -> dict:
        """The checked dict; the first problem raises."""
        if not isinstance(value, _MappingABC):
            raise self.fail(path, value)
        refuse_unknown(value, self.fields, path)
        for key in self.required:
            if key not in value:
                raise BadValueError(join_path(path, key), "missing required value")
        return {k: self.fields[k].check(v, join_path(path, str(k))) for k, v in value.items()}


def refuse_unknown(data: _MappingABC[str, _AnyT], known: Iterable[str], path: str = "") -> None:
    """:class:`BadValueError` naming the first unknown key of ``data`` and listing the ``known`` ones."""
    known = list(known)
    for key in data:
        if key not in known:
            raise BadValueError(join_path(path, str(key)), f"unknown key (expected one of: {', '.join(known)})")


class Checker:
    """Collects the problems of one document, one line each: ``<source>: <where(path)><message>``.

    Args:
        source: What is being checked (a file name, ``"nmpc"``); "" for none.
        where: Format of the location, with ``{path}``; ``"{path}: "`` by default.
        top: How the top level (path "") is shown.

    """

    def __init__(self, source: str = "", *, where: str = "{path}: ", top: str = "(top level)") -> None:
        self.source = source
        self.where = where
        self.top = top
        self.errors: list[str] = []

    def fail(self, path: str, message: str) -> None:
        """Record one problem at ``path``."""
        loc = self.where.format(path=path or self.top)
        self.errors.append(f"{self.source}: {loc}{message}" if self.source else f"{loc}{message}")

    def check(self, value: _AnyT, path: str, spec: Spec) -> _AnyT:
        """``spec.check(value)``, or None after recording its problem."""
        try:
            return spec.check(value, path)
        except BadValueError as exc:
            self.fail(exc.path, exc.message)
            return None

    def get(self, data: _MappingABC[str, _AnyT], key: str, path: str, spec: Spec, *, default: _AnyT = MISSING) -> _AnyT:
        """``data[key]`` checked by ``spec`` (``path`` is the mapping's own path); ``default`` when absent.

        A key that is absent with no default gives None (a required key is reported by :meth:`mapping`).
        """
        if key not in data:
            return None if default is MISSING else default
        return self.check(data[key], join_path(path, key), spec)

    def mapping(self, data: _AnyT, path: str, *, required: Iterable[str] = (), optional: Iterable[str] = ()) -> dict:
        """The entries of a mapping with known keys only; unknown and missing required keys are recorded."""
        required, optional = list(required), list(optional)
        known = [*required, *optional]
        if not isinstance(data, _MappingABC):
            self.fail(path, f"expected a mapping with keys {', '.join(known)}, got {describe(data)}")
            return {}
        for key in data:
            if key not in known:
                self.fail(join_path(path, str(key)), f"unknown key (expected one of: {', '.join(known)})")
        for key in required:
            if key not in data:
                self.fail(join_path(path, key), "missing required value")
        return {k: v for k, v in data.items() if k in known}

    def sequence(self, value: _AnyT, path: str, what: str) -> list | None:
        """A list (unchecked items), or None after recording "expected a list of <what>"."""
        if isinstance(value, (str, bytes, _MappingABC)) or not isinstance(value, _SequenceABC):
            self.fail(path, f"expected a list of {what}, got {describe(value)}")
            return None
        return list(value)

    def raise_if_any(self, error: Callable[[str], Exception] | None = None) -> None:
        """Raise ``error(message)`` (a :class:`ValidationError` by default) when any problem was recorded.

        The message is one line (:func:`one_line`): the first problem, then how many more and each of
        them. A :class:`ValidationError` subclass gets the list too (its ``problems``).
        """
        if not self.errors:
            return
        if error is None:
            raise ValidationError(self.errors)
        if isinstance(error, type) and issubclass(error, ValidationError):
            raise error(self.errors)
        raise error(one_line(self.errors, self.source or None))


def named_numbers(
    c: Checker, value: _AnyT, path: str, names: _SequenceABC[str], spec: Spec | Callable[[int], Spec], *,
    default: _SequenceABC[float] | None = None, example: str = "", note: str = "",
) -> list[float] | None:
    """One number per name: a list in the order of ``names`` or a mapping by name (a name left out keeps
    its ``default``, 0 without one); None after a problem, which ``c`` records.

    Args:
        c: The checker that records the problems.
        value: What the user wrote.
        path: Its key path (``sensors.noise_std``).
        names: The names, in list order (``x, y, theta, phi``).
        spec: The spec of every entry, or a function of the entry's index giving it.
        default: The values of names not given (zeros when None).
        example: A mapping shown in the message for a value of the wrong kind (``{x: 0.001}``).
        note: What the numbers are, shown in that message too.

    """
    listed = f"{len(names)} numbers [{', '.join(names)}]"
    out = [0.0] * len(names) if default is None else [float(v) for v in default]
    if isinstance(value, _MappingABC):
        entries = c.mapping(value, path, optional=names)
        ok = len(entries) == len(value)  # an unknown name was recorded
        items = [(list(names).index(k), join_path(path, k), v) for k, v in entries.items()]
    else:
        mapping = f"a mapping like {example}" if example else "a mapping by name"
        seq = c.sequence(value, path, f"{listed}{f' ({note})' if note else ''} or {mapping}")
        if seq is None:
            return None
        if len(seq) != len(names):
            c.fail(path, f"expected {listed}, got {len(seq)}")
            return None
        ok = True
        items = [(i, join_path(path, i), v) for i, v in enumerate(seq)]
    for i, p, v in items:
        r = c.check(v, p, spec if isinstance(spec, Spec) else spec(i))
        if r is None:
            ok = False
        else:
            out[i] = r
    return out if ok else None


# --- settings dataclasses ----------------------------------------------------------------------------


def setting(default: _AnyT = MISSING, spec: Spec | None = None, *, doc: str = "",
            default_factory: Callable[[], _AnyT] | None = None, **kwargs: _AnyT) -> _AnyT:
    """A dataclass field that carries its spec (and a short doc for messages) in its metadata.

    No ``default`` (and no ``default_factory``) makes the setting required (use ``kw_only=True`` on
    the dataclass). Other keyword arguments go to :func:`dataclasses.field`.
    """
    metadata = {**kwargs.pop("metadata", {}), _SPEC_KEY: spec or AnyValue(), _DOC_KEY: doc}
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=metadata, **kwargs)
    return dataclasses.field(default=default, metadata=metadata, **kwargs)


def spec_of(f: dataclasses.Field) -> Spec | None:
    """The spec declared on a dataclass field by :func:`setting` (None for a plain field)."""
    return f.metadata.get(_SPEC_KEY)


def setting_names(cls: type) -> tuple[str, ...]:
    """The accepted keys of a settings dataclass: its init fields, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(cls) if f.init)


def _owner_prefix(owner: str) -> str:
    return f"{owner}: " if owner else ""


def check_fields(obj: _AnyT, *, owner: str = "") -> None:
    """Check every field of a dataclass instance against its spec and store the canonical values.

    Meant for ``__post_init__`` (works on frozen dataclasses too). Fields without a spec are left alone.

    Raises:
        SettingsError: listing every bad field as ``<owner>: setting '<name>': expected ..., got ...``.

    """
    c = Checker(owner, where="setting '{path}': ")
    for f in dataclasses.fields(obj):
        spec = spec_of(f)
        if spec is None:
            continue
        value = getattr(obj, f.name)
        try:
            checked = spec.check(value, f.name)
        except BadValueError as exc:
            c.fail(exc.path, exc.message)
            continue
        object.__setattr__(obj, f.name, checked)
    c.raise_if_any(SettingsError)


def settings_from(cls: type, data: _MappingABC[str, _AnyT] | None, *, owner: str = "", **fixed: _AnyT) -> _AnyT:
    """Build the settings dataclass ``cls`` from a user's mapping, every key checked.

    Args:
        cls: A dataclass whose fields were declared with :func:`setting`.
        data: The user's settings (key -> value); None is an empty mapping.
        owner: Who the settings are for (``"lqr"``), first in every message.
        **fixed: Values the program supplies (e.g. ``Ts``); they are not user keys.

    Raises:
        SettingsError: unknown keys (``<owner>: unknown setting(s) [...]; known: [...]``), missing
            required settings (``<owner>: missing setting 'k' (doc)``) and every bad value.

    """
    data = {} if data is None else data
    if not isinstance(data, _MappingABC):
        raise SettingsError([f"{_owner_prefix(owner)}expected a mapping of setting names to values, got "
                             f"{describe(data)}"])
    names = [n for n in setting_names(cls) if n not in fixed]
    problems = []
    unknown = sorted(str(k) for k in data if k not in names)
    if unknown:
        problems.append(f"{_owner_prefix(owner)}unknown setting(s) {unknown}; known: {sorted(names)}")
    for f in dataclasses.fields(cls):
        if f.name in names and f.name not in data and f.default is MISSING and f.default_factory is MISSING:
            doc = f.metadata.get(_DOC_KEY, "")
            problems.append(f"{_owner_prefix(owner)}missing setting '{f.name}'" + (f" ({doc})" if doc else ""))
    if problems:
        raise SettingsError(problems)
    try:
        return cls(**{k: v for k, v in data.items() if k in names}, **fixed)
    except SettingsError as exc:  # from check_fields in __post_init__: say whose settings they are
        prefix = _owner_prefix(owner)
        raise SettingsError([p if p.startswith(prefix) else prefix + p for p in exc.problems]) from None


# --- YAML documents ----------------------------------------------------------------------------------


def yaml_problem(exc: Exception) -> str:
    """A YAML parse error on one line: "line L, column C: <problem>" (PyYAML's own text spans several lines)."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return f"{where}{problem}"


_LOADER: type | None = None


def _loader() -> type:
    """PyYAML's safe loader (the C one when PyYAML was built with libyaml) refusing duplicate keys."""
    global _LOADER
    if _LOADER is None:
        import yaml
        from yaml.constructor import ConstructorError

        base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        merge_tag = "tag:yaml.org,2002:merge"

        class _UniqueKeyLoader(base):  # type: ignore[misc, valid-type]
            def construct_mapping(self, node: _AnyT, deep: bool = False) -> _AnyT:
                seen: set = set()
                for key_node, _ in getattr(node, "value", ()):
                    if key_node.tag == merge_tag:
                        continue
                    key = self.construct_object(key_node, deep=deep)
                    try:
                        duplicate = key in seen
                        seen.add(key)
                    except TypeError:  # unhashable key: PyYAML itself refuses it below
                        continue
                    if duplicate:
                        raise ConstructorError("while constructing a mapping", node.start_mark,
                                               f"found duplicate key {key!r}", key_node.start_mark)
                return super().construct_mapping(node, deep=deep)

        # YAML 1.1 (PyYAML) reads 1e-3 and 2e1 as strings (it wants a dot: 1.0e-3); an engineer writes
        # them as numbers, as YAML 1.2 and every other number parser here (--set, --param) do
        import re

        _UniqueKeyLoader.add_implicit_resolver(
            "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
            list("-+0123456789"))
        _LOADER = _UniqueKeyLoader
    return _LOADER


def read_yaml(path: str | os.PathLike[str], *, what: str, error: type[Exception], source: str | None = None,
              not_found: bool = False) -> _AnyT:
    """Read and parse a YAML file (:func:`load_yaml`); every way it can fail is one line ``error``.

    Args:
        path: The file.
        what: How the messages name the file ("scenario", "parameter", "sweep", ...).
        error: The exception type raised, with the message as its only argument.
        source: How the messages name the path (default: the path as given).
        not_found: Word a missing file as "<what> file not found" instead of the OS's reason.

    """
    import yaml

    src = str(path) if source is None else source
    try:
        return load_yaml(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        if not_found:
            raise error(f"{src}: {what} file not found") from exc
        raise error(f"{src}: cannot read {what} file ({exc.strerror or exc})") from exc
    except OSError as exc:
        raise error(f"{src}: cannot read {what} file ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{src}: not a UTF-8 text file (byte {exc.start}: {exc.reason})") from exc
    except yaml.YAMLError as exc:
        raise error(f"{src}: not valid YAML ({yaml_problem(exc)})") from exc


def read_named_yaml(spec: str | os.PathLike[str], builtins: Callable[[], _MappingABC[str, Path]], *, what: str,
                    error: type[Exception]) -> tuple[_AnyT, str, Path]:
    """(data, source, path) of the YAML file a built-in name or a path names (:func:`uavrig.resources.builtin_or_path`).

    ``source`` is how messages show the file (:func:`uavrig.resources.display_path`); every failure is one
    line ``error`` (:func:`read_yaml`, a missing file worded as "<what> file not found").
    """
    path = builtin_or_path(str(spec), builtins, what=what, error=error)
    source = display_path(path)
    return read_yaml(path, what=what, error=error, source=source, not_found=True), source, path


def load_yaml(text: str | bytes) -> _AnyT:
    """Parse one YAML document safely; a key given twice in one mapping is an error.

    Uses PyYAML's C parser when available (faster on long files).

    Raises:
        yaml.YAMLError: a syntax error or a duplicate key; :func:`yaml_problem` words it on one line.

    """
    import yaml

    return yaml.load(text, Loader=_loader())  # noqa: S506 - a SafeLoader subclass
