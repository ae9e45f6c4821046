"""Settings files: a controller's preset and settings in one YAML file (``--settings FILE``).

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

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavrig import validate as v
from uavrig.resources import display_path

_KEYS = ("controller", "preset", "settings", "tune")


class SettingsFileError(ValueError):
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
    top = c.mapping(data, "", required=("controller",), optional=[k for k in _KEYS if k != "controller"])
    c.raise_if_any(SettingsFileError)
    ctrl = c.get(top, "controller", "", v.String(nonempty=True))
    preset = c.get(top, "preset", "", v.Optional(v.String(nonempty=True)), default=None)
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


__all__ = ["SettingsFile", "SettingsFileError", "load_settings_file", "settings_file_text"]
