"""Finding controllers by name and building them from a preset.

A controller is named either

* by its registered name: an entry point in the ``uavrig.controllers`` group (the built-in
  ``pole-placement``, ``lqr``, ``nmpc`` are declared in uavrig's pyproject.toml; a user's package
  declares its own the same way, see ``docs/plugins.md``), or
* by a file and a class: ``path/to/file.py:ClassName`` (the file is loaded as a module), or a
  module and a class: ``package.module:ClassName``.

Two different entry points with the same name are refused: the name would be ambiguous.

Settings files (the end of this module) hold a controller's preset and settings in one YAML file
(``--settings FILE``).

``uavrig tune`` writes its winner as one (``DIR/best.yaml``); ``sim``, ``compare``, ``sweep``,
``analyze`` and ``export-c`` take one with ``--settings FILE``, and a sweep file's controller entry
with ``settings: FILE``::

    controller: lqr            # the controller the settings are for
    preset: design2            # the preset they go over (optional)
    settings: {Q: [...], R: [...]}
    tune: {...}                # optional, not read: where the settings came from

The settings go over the preset's (nested mappings merged key by key), and ``--set`` goes over them.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import Any

from uavrig import validate as v
from uavrig.controller import Controller, DesignModel
from uavrig.errors import InputError
from uavrig.resources import display_path

GROUP = "uavrig.controllers"


class RegistryError(InputError, LookupError):
    """A controller name, file, class or preset could not be resolved; the message says what is available."""


@dataclass(frozen=True)
class ControllerEntry:
    """One registered controller.

    Attributes:
        name: Registered name (the entry point's name).
        target: What the entry point points to, ``module:Class``.
        distribution: Name of the installed distribution that declares it ("" if unknown).

    """

    name: str
    target: str
    distribution: str = ""


def _entry_points() -> list[EntryPoint]:
    return list(entry_points(group=GROUP))


def registered() -> dict[str, ControllerEntry]:
    """All controllers declared in the ``uavrig.controllers`` entry-point group, by name.

    The same target declared twice (an installed distribution seen through two paths) counts once.

    Raises:
        RegistryError: when two different targets are registered under one name.

    """
    found: dict[str, ControllerEntry] = {}
    for ep in _entry_points():
        dist = getattr(ep, "dist", None)
        entry = ControllerEntry(ep.name, ep.value, getattr(dist, "name", "") if dist is not None else "")
        old = found.get(ep.name)
        if old is not None and old.target != entry.target:
            raise RegistryError(
                f"controller name '{ep.name}' is registered twice in entry-point group '{GROUP}': "
                f"{old.target} ({old.distribution or 'unknown distribution'}) and "
                f"{entry.target} ({entry.distribution or 'unknown distribution'}); rename one of them"
            )
        found[ep.name] = entry
    return dict(sorted(found.items()))


def available() -> list[str]:
    """Registered controller names, sorted."""
    return list(registered())


def is_file_spec(spec: str) -> bool:
    """True when ``spec`` names a class in a file or module (``path.py:Class`` or ``module:Class``)."""
    return ":" in spec


def _check_class(obj: Any, where: str) -> type[Controller]:
    if not (inspect.isclass(obj) and issubclass(obj, Controller)):
        raise RegistryError(f"{where} is not a subclass of uavrig.controller.Controller (got {obj!r})")
    if inspect.isabstract(obj):
        missing = sorted(getattr(obj, "__abstractmethods__", ()))
        raise RegistryError(f"{where} is abstract: it does not implement {', '.join(missing)}")
    return obj


def _load_file(path_text: str, class_name: str) -> type[Controller]:
    path = Path(path_text).expanduser()
    if not path.is_file():
        raise RegistryError(f"controller file '{path_text}' not found (expected path/to/file.py:ClassName)")
    path = path.resolve()
    # keyed on the contents too: a file edited since it was loaded is loaded again (its new code runs)
    digest = hashlib.sha1(str(path).encode() + b"\0" + path.read_bytes()).hexdigest()[:10]
    mod_name = f"uavrig_user_{path.stem}_{digest}"
    module = sys.modules.get(mod_name)
    if module is None:
        spec = importlib.util.spec_from_file_location(mod_name, path)
        if spec is None or spec.loader is None:
            raise RegistryError(f"cannot load '{path_text}' as a Python module")
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module  # dataclasses and pickling look the module up here
        try:
            with _folder_on_path(path.parent):  # `from my_gains import Q` finds my_gains.py beside the file
                spec.loader.exec_module(module)
        except SyntaxError as exc:
            del sys.modules[mod_name]
            raise RegistryError(f"controller file '{path_text}', line {exc.lineno}: syntax error ({exc.msg})") from exc
        except Exception as exc:
            del sys.modules[mod_name]
            raise RegistryError(f"controller file '{path_text}' failed to import, {_where_in(exc, path)}: "
                                f"{type(exc).__name__}: {exc}") from exc
    return _get_class(module, class_name, f"'{path_text}'")


@contextlib.contextmanager
def _folder_on_path(folder: Path) -> Iterator[None]:
    """``folder`` first on ``sys.path`` while a plugin file runs, as Python puts a script's folder there:
    the file imports the modules beside it by name. ``sys.path`` is as it was afterwards.
    """
    entry = str(folder)
    if entry in sys.path:
        yield
        return
    sys.path.insert(0, entry)
    try:
        yield
    finally:
        with contextlib.suppress(ValueError):
            sys.path.remove(entry)


def _where_in(exc: BaseException, path: Path) -> str:
    """'line N' of the deepest traceback frame of ``exc`` inside the file ``path`` ('at import' if none)."""
    line = None
    tb = exc.__traceback__
    while tb is not None:
        if Path(tb.tb_frame.f_code.co_filename) == path:
            line = tb.tb_lineno
        tb = tb.tb_next
    return f"line {line}" if line is not None else "at import"


def _get_class(module: Any, class_name: str, where: str) -> type[Controller]:
    if not hasattr(module, class_name):
        candidates = sorted(
            n for n, v in vars(module).items()
            if inspect.isclass(v) and issubclass(v, Controller) and v is not Controller and not inspect.isabstract(v)
        )
        hint = f"; controller classes there: {', '.join(candidates)}" if candidates else "; it defines no Controller"
        raise RegistryError(f"{where} has no class '{class_name}'{hint}")
    return _check_class(getattr(module, class_name), f"'{class_name}' in {where}")


def load_controller_class(spec: str) -> type[Controller]:
    """The controller class named by ``spec``: a registered name, ``file.py:Class`` or ``module:Class``.

    Raises:
        RegistryError: unknown name (the message lists the registered ones), missing file or class,
            or a class that is not a concrete :class:`~uavrig.controller.Controller`.

    """
    if not spec or not isinstance(spec, str):
        raise RegistryError(f"expected a controller name or path.py:Class, got {spec!r}")
    if is_file_spec(spec):
        where, _, class_name = spec.rpartition(":")
        if not where or not class_name:
            raise RegistryError(f"'{spec}': expected path/to/file.py:ClassName or package.module:ClassName")
        if where.endswith(".py") or "/" in where or "\\" in where:
            return _load_file(where, class_name)
        try:
            module = importlib.import_module(where)
        except ModuleNotFoundError as exc:
            raise RegistryError(f"'{spec}': module '{where}' not found ({exc})") from exc
        return _get_class(module, class_name, f"module '{where}'")
    entries = registered()
    if spec not in entries and spec.endswith(".py"):
        raise RegistryError(f"'{spec}': a controller file needs its class, as {spec}:ClassName")
    if spec not in entries:
        names = ", ".join(entries) or "none"
        raise RegistryError(
            f"unknown controller '{spec}'; registered controllers: {names} "
            f"(or pass path/to/file.py:ClassName)"
        )
    target = entries[spec].target
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise RegistryError(
            f"controller '{spec}' is registered as {target}, but module '{module_name}' cannot be imported ({exc})"
        ) from exc
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise RegistryError(f"controller '{spec}' is registered as {target}, but '{part}' is not defined there")
        obj = getattr(obj, part)
    return _check_class(obj, f"controller '{spec}' ({target})")


def merge_settings(base: Mapping[str, Any], overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """``base`` with ``overrides`` applied; nested mappings are merged key by key, anything else replaced."""
    out = dict(base)
    for key, value in (overrides or {}).items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_settings(out[key], value)
        else:
            out[key] = value
    return out


def resolve_settings(
    cls: type[Controller], preset: str | None = None, overrides: Mapping[str, Any] | None = None
) -> tuple[str, dict[str, Any]]:
    """The preset name actually used and its settings merged with ``overrides``.

    ``preset=None`` takes the class's ``default_preset``. A controller without presets accepts
    ``preset=None`` only (its settings are then the overrides alone, preset name "").

    Raises:
        RegistryError: an unknown preset (the message lists the presets), or a controller whose
            ``default_preset`` is not one of its presets.

    """
    presets = dict(cls.presets or {})
    label = cls.name or cls.__name__
    if preset is None:
        preset = cls.default_preset or ""
        if not preset and presets:
            raise RegistryError(f"controller '{label}' has presets {sorted(presets)} but no default_preset")
    if not preset and not presets:
        return "", merge_settings({}, overrides)
    if preset not in presets:
        listed = ", ".join(presets) or "none"
        raise RegistryError(f"controller '{label}' has no preset '{preset}'; presets: {listed}")
    return preset, merge_settings(presets[preset], overrides)


def build_controller(
    spec: str | type[Controller],
    design: DesignModel,
    *,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    settings: Mapping[str, Any] | None = None,
) -> Controller:
    """Find the controller ``spec`` (name, ``file.py:Class``, or a class) and build it for ``design``.

    The one place controllers are constructed (the closed loop, the model commands and the exports
    all come here), so every controller carries the preset it was built from.

    Args:
        spec: Registered name, ``path/to/file.py:ClassName``, ``module:ClassName`` or the class itself.
        design: The design model (parameters, linearization, Ts).
        preset: Preset name; the class's ``default_preset`` when None.
        overrides: Settings that replace the preset's (nested mappings merged key by key).
        settings: The complete settings when they are already resolved (e.g. by
            :func:`uavrig.sim.resolve`, which also applies a scenario's choices); ``preset`` then only
            names the preset they came from, and ``overrides`` must be None.

    Returns:
        The constructed controller; the preset actually used is in its ``preset`` attribute.

    Raises:
        RegistryError: an unknown controller or preset.
        ValueError: (and whatever else the controller's constructor raises) bad settings.

    """
    cls = spec if inspect.isclass(spec) else load_controller_class(spec)
    cls = _check_class(cls, repr(cls))
    if settings is not None:
        if overrides is not None:
            raise ValueError("build_controller: give either resolved settings or overrides, not both")
        preset_name, resolved = preset or "", dict(settings)
    else:
        preset_name, resolved = resolve_settings(cls, preset, overrides)
    ctrl = cls(design, resolved)
    ctrl.preset = preset_name
    return ctrl


# --- settings files -----------------------------------------------------------------------------

_SETTINGS_FILE_KEYS = ("controller", "preset", "settings", "tune")


class SettingsFileError(InputError, ValueError):
    """A settings file is missing, malformed, or for another controller (one line naming the key)."""


@dataclass(frozen=True)
class SettingsFile:
    """A checked settings file.

    Attributes:
        controller: The controller it is for.
        preset: The preset the settings go over (None: the controller's default, or the scenario's choice).
        settings: The settings over the preset's.
        source: The file, as the messages name it.
        info: The file's ``tune`` mapping (where it came from), not used to build anything.

    """

    controller: str
    preset: str | None
    settings: Mapping[str, Any]
    source: str = ""
    info: Mapping[str, Any] = field(default_factory=dict)


def load_settings_file(path: str | Path, *, controller: str | None = None) -> SettingsFile:
    """Read and check a settings file; ``controller``: the controller it must be for.

    Raises:
        SettingsFileError: an unreadable file, an unknown key, a bad value, an unknown preset, or a file for
            another controller than ``controller``.

    """
    from uavrig.registry import RegistryError, load_controller_class, resolve_settings

    source = display_path(Path(path))
    data = v.read_yaml(path, what="settings", error=SettingsFileError, source=source, not_found=True)
    c = v.Checker(source)
    top = c.mapping(data, "", required=("controller",), optional=[k for k in _SETTINGS_FILE_KEYS if k != "controller"])
    c.raise_if_any(SettingsFileError)
    ctrl = c.get(top, "controller", "", v.String(nonempty=True))
    preset = c.get(top, "preset", "", v.Nullable(v.String(nonempty=True)), default=None)
    settings = top.get("settings", {}) or {}
    if not isinstance(settings, Mapping):
        c.fail("settings", f"expected a mapping of setting name to value, got {v.describe(settings)}")
    info = top.get("tune", {}) or {}
    c.raise_if_any(SettingsFileError)
    if controller is not None and ctrl != controller:
        raise SettingsFileError(f"{source}: controller: the settings are for '{ctrl}', not for '{controller}'")
    try:
        resolve_settings(load_controller_class(ctrl), preset)
    except RegistryError as exc:
        raise SettingsFileError(f"{source}: {'preset' if preset else 'controller'}: {exc}") from exc
    return SettingsFile(controller=ctrl, preset=preset, settings=dict(settings), source=source,
                        info=dict(info) if isinstance(info, Mapping) else {})


def settings_file_text(controller: str, preset: str | None, settings: Mapping[str, Any],
                       info: Mapping[str, Any] | None = None, comment: str = "") -> str:
    """The YAML text of a settings file (read back by :func:`load_settings_file`)."""
    import yaml

    data: dict[str, Any] = {"controller": controller}
    if preset:
        data["preset"] = preset
    data["settings"] = dict(settings)
    if info:
        data["tune"] = dict(info)
    head = "".join(f"# {line}\n" for line in comment.splitlines()) if comment else ""
    return head + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)
