"""What the ``uavrig`` command modules share: the error type, argparse types, the one ``KEY=VALUE``
parser, the rig-parameter options, the video options and the early output checks (the exit codes
are :mod:`uavrig.errors`'s).

This module imports nothing heavy at import time (no NumPy, MuJoCo, python-control), so every
command can check its arguments before it loads what its work needs. It imports no command module
(they import it), so there is no import cycle between the commands.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import sys
import textwrap
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from uavrig.errors import EXIT_USAGE, ControllerError, InputError


# --- errors (the exit codes: uavrig.errors) ---------------------------------------------------------------
class CLIError(InputError):
    """A user-facing error: printed as 'uavrig: error: ...' with exit code 2."""


class ControllerRaised(ControllerError):  # noqa: N818 - it names what happened, as the message does
    """The controller's own code raised; printed as one line, the plugin's traceback below it, exit code 3.

    Attributes:
        message: The one-line summary ("controller 'X' raised ValueError in step() at t = 0.35 s: ...").
        details: The plugin's traceback (printed below the line), or "".

    """

    def __init__(self, message: str, details: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.details = details


# --- argparse types ---------------------------------------------------------------------------------------
#: Largest video or image size accepted on the command line [px] (8K UHD; larger frames exhaust the
#: offscreen buffer and memory long after the simulation has run).
MAX_SIZE = (7680, 4320)


class HelpFormatter(argparse.HelpFormatter):
    """argparse's help layout, but a line is never broken inside a hyphenated name (``robust-load``)."""

    def _split_lines(self, text: str, width: int) -> list[str]:  # argparse's hook for wrapping help text
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


class OneLineParser(argparse.ArgumentParser):
    """argparse with a usage error as one line, like every other bad input (exit code 2); help lines
    are not broken inside hyphenated names.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse's hook
        command = self.prog.removeprefix("uavrig").strip()
        where = f"{command}: " if command else ""
        sys.stderr.write(f"uavrig: error: {where}{message} (see {self.prog} --help)\n")
        sys.exit(EXIT_USAGE)

    def parse_known_args(self, args=None, namespace=None):  # noqa: ANN001, ANN201, D102 - argparse's hook
        # A subcommand's parser gets every word after the subcommand: what it does not know is the
        # subcommand's unrecognized argument (argparse would report it as the top-level parser's,
        # pointing at `uavrig --help`).
        namespace, extras = super().parse_known_args(args, namespace)
        if extras and " " in self.prog:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return namespace, extras


def hold_folder_lock(held: contextlib.ExitStack, folder: str | Path) -> None:
    """Hold an output folder's lock until ``held`` closes (:func:`uavrig.files.folder_lock`).

    Raises:
        CLIError: another uavrig process holds it (naming its pid), or the folder cannot be made.

    """
    from uavrig.files import OutputLockError, OutputPathError, folder_lock

    try:
        held.enter_context(folder_lock(folder))
    except OutputLockError as exc:  # its message names the folder and the process that holds it
        raise CLIError(str(exc)) from exc
    except OutputPathError as exc:
        raise CLIError(f"--out {folder}: {exc}") from exc


def size_arg(text: str) -> tuple[int, int]:
    """Parse a WxH video size for argparse: even numbers of at least 16 px, at most :data:`MAX_SIZE`."""
    from uavrig.render.video import parse_size

    try:
        width, height = parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    if width > MAX_SIZE[0] or height > MAX_SIZE[1]:
        raise argparse.ArgumentTypeError(
            f"size at most {MAX_SIZE[0]}x{MAX_SIZE[1]} (8K) is accepted, got '{text}'")
    return width, height


def fps_arg(text: str) -> float:
    """Parse a frame rate for argparse (checked by :func:`uavrig.render.video.parse_fps`)."""
    from uavrig.render.video import parse_fps

    try:
        return parse_fps(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def out_arg(text: str) -> str:
    """An output path for argparse, refused when empty (``--out ""`` would silently mean the current
    folder, or the default one); ``.`` names the current folder.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty one (use . for the current folder)")
    return text


def out_path_arg(text: str) -> Path:
    """:func:`out_arg` as a Path."""
    return Path(out_arg(text))


def positive_float(text: str) -> float:
    """Parse a finite number > 0 for argparse."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got '{text}'") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number, got '{text}'")
    return value


def add_video_options(p: argparse.ArgumentParser, *, png: bool = False, progress_flag: bool = True) -> None:
    """``--fps``, ``--size``, ``--antialias``, ``--camera`` (and ``--no-progress``) for a command that renders.

    ``png``: the command also writes a single frame with ``--png`` (its default size is smaller).
    """
    p.add_argument("--fps", type=fps_arg, default=30.0, help="video frames per second (default 30)")
    size_help = "video size in pixels, even numbers, at most 7680x4320 (default 1280x720"
    size_help += "; 640x480 for --png)" if png else ")"
    p.add_argument("--size", type=size_arg, default=None, metavar="WxH", help=size_help)
    p.add_argument("--antialias", type=int, choices=(0, 2, 4, 8), default=0, metavar="N",
                   help="multisampling of the video frames: 0 (default, fastest), 2, 4 or 8 (4: about 3x slower)")
    p.add_argument("--camera", default="work", choices=CAMERAS,
                   help="work: the area the run uses, its motion and targets (default); front: the whole "
                        "travel range; close: follows the trolley")
    p.add_argument("--plots", action="store_true", help="a strip chart of x, y and phi under the view")
    if progress_flag:
        p.add_argument("--no-progress", action="store_true", help="no progress bar")


def video_settings(args: argparse.Namespace) -> None:
    """Fill in ``args.size`` (default size when not given), ``args.size_given`` and ``args.render_settings``."""
    from uavrig.render.video import DEFAULT_SIZE

    args.size_given = args.size is not None
    if args.size is None:
        args.size = DEFAULT_SIZE
    args.render_settings = render_settings_from(args)


#: ``--camera`` choices: (MuJoCo camera, framing) each.
CAMERAS: dict[str, tuple[str, str]] = {"work": ("front", "work"), "front": ("front", "travel"),
                                       "close": ("close", "work")}


def render_settings_from(args: argparse.Namespace, **changes: Any) -> Any:
    """``RenderSettings`` from ``--antialias``, ``--camera`` and ``--plots`` (``changes`` applied over them)."""
    from uavrig.render.frames import RenderSettings

    camera, framing = CAMERAS[args.camera]
    values: dict[str, Any] = {"antialias": args.antialias, "camera": camera, "framing": framing,
                              "plots": bool(getattr(args, "plots", False))}
    return RenderSettings(**{**values, **changes})


# --- KEY=VALUE ------------------------------------------------------------------------------------------
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def _value(text: str, flag: str, key: str) -> Any:
    import yaml

    from uavrig.validate import yaml_problem

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CLIError(f"{flag} {key}: the value {text!r} is not valid YAML ({yaml_problem(exc)})") from exc
    if isinstance(value, str) and _NUMBER.fullmatch(value.strip()):
        value = float(value)  # YAML 1.1 reads 1e-3 (no dot) as a string; on the command line it is a number
    return value


def parse_assignments(items: Iterable[str], flag: str = "--set", *, rig: bool = False) -> dict[str, Any]:
    """``["a=1", "b.c=[1, 2]"]`` -> ``{"a": 1, "b": {"c": [1, 2]}}``: the one ``KEY=VALUE`` parser.

    Values are read as YAML (numbers, booleans, lists, strings; ``1e-3`` is a number); dotted keys
    make nested mappings. ``rig``: the items are rig parameters (the error's example says so).

    Raises:
        CLIError: an item without ``=`` or with an empty key, a value that is not valid YAML, or a
            key given a value and then used as a mapping.

    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            example = (f"{flag} m1=0.5 or {flag} phi_damping=absolute" if rig  # rig parameters
                       else f"{flag} r=0.5 or {flag} solver.max_iter=3")
            raise CLIError(f"{flag} expects KEY=VALUE (e.g. {example}), got {item!r}")
        value = _value(text, flag, key)
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise CLIError(f"{flag} {key}: '{part}' was already given a value")
            node = child
        node[parts[-1]] = value
    return out


# --- rig parameters -------------------------------------------------------------------------------------
class _AppendWithFlag(argparse.Action):
    """Append ``(option string, value)``: messages then name the flag the user typed."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        items = list(getattr(namespace, self.dest, None) or [])
        items.append((option_string or "--param", values))
        setattr(namespace, self.dest, items)


def add_rig_options(p: argparse.ArgumentParser, *, set_alias: bool = False) -> None:
    """``--params FILE.yaml`` and ``--param KEY=VALUE`` (repeatable): the rig's parameters.

    ``set_alias``: ``--set KEY=VALUE`` means ``--param`` too (the model commands, which have no
    controller settings, have always spelled it so).
    """
    p.add_argument("--params", metavar="FILE.yaml",
                   help="YAML mapping of rig parameters (names as in docs/model.md: m1, l, thrust_max, ...)")
    p.add_argument("--param", action=_AppendWithFlag, default=[], dest="rig_items", metavar="KEY=VALUE",
                   help="set one rig parameter, e.g. --param m1=0.5 or --param phi_damping=absolute (repeatable; "
                        "applied after --params and the scenario's params)")
    if set_alias:
        p.add_argument("--set", action=_AppendWithFlag, dest="rig_items", metavar="KEY=VALUE",
                       help="the same as --param (kept for compatibility)")


def add_settings_option(p: argparse.ArgumentParser, *, several: bool = False, rig_help: str | None = None) -> None:
    """``--set KEY=VALUE`` (repeatable): controller settings.

    ``several``: the command runs several controllers (``compare``): ``--set NAME.KEY=VALUE`` sets one
    controller's setting, ``--set KEY=VALUE`` every controller's that knows the key
    (:func:`settings_per_controller`). ``rig_help``: where the help says rig parameters are set (default:
    ``--param``).
    """
    text = "override a controller setting (value read as YAML; dotted keys for nested settings); repeatable"
    if several:
        text = ("override a controller setting: NAME.KEY=VALUE for the controller NAME of --ctrl, KEY=VALUE for "
                "every controller that knows KEY (value read as YAML); repeatable")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help=f"{text}. {rig_help or 'Rig parameters are set with --param'}")


#: ``--ctrl``'s help text (a command running a linear design only says so in its own).
CTRL_HELP = "controller: a registered name (pole-placement, lqr, nmpc, ...) or path/to/file.py:ClassName"
LINEAR_CTRL_HELP = "a linear controller (pole-placement, lqr, ...) or path/to/file.py:ClassName"


def add_controller_options(
    p: argparse.ArgumentParser, *, several: bool = False, required: bool = True, settings: bool = True,
    ctrl_help: str = CTRL_HELP, preset_default: str = "the controller's default", set_over_file: bool | None = None,
) -> None:
    """The controller options: ``--ctrl NAME`` (``A,B,...`` with ``several``), ``--preset P`` (one
    controller only), ``--settings FILE`` (:func:`add_settings_file_option`) and, with ``settings``,
    ``--set KEY=VALUE`` (:func:`add_settings_option`).

    ``preset_default`` words what ``--preset`` defaults to in the help; ``set_over_file`` (default:
    ``settings``) says whether the command has a controller ``--set`` that goes over the settings file.
    """
    if several:
        p.add_argument("--ctrl", required=required, metavar="A,B,...",
                       help="comma-separated controllers, e.g. pole-placement,lqr,nmpc (each as for sim's --ctrl)")
    else:
        p.add_argument("--ctrl", required=required, metavar="NAME", help=ctrl_help)
        p.add_argument("--preset", metavar="P", help=f"controller preset (default: {preset_default})")
    add_settings_file_option(p, several=several, with_set=settings if set_over_file is None else set_over_file)
    if settings:
        add_settings_option(p, several=several)


def add_settings_file_option(p: argparse.ArgumentParser, *, several: bool = False, with_set: bool = True) -> None:
    """``--settings FILE``: a settings file (``uavrig tune``'s ``best.yaml``, docs/tune.md): its controller's
    preset (unless ``--preset`` is given) and settings, under ``--set`` (``with_set``: the command's ``--set``
    sets controller settings; ``analyze``'s sets rig parameters).
    """
    which = "the controller of --ctrl it names" if several else "the --ctrl controller"
    over = "--preset and --set go over them" if with_set else "--preset goes over its preset"
    p.add_argument("--settings", type=Path, metavar="FILE", dest="settings_file",
                   help=f"a settings file (e.g. uavrig tune's best.yaml): preset and settings for {which} "
                        f"({over})")


def settings_file_arg(args: argparse.Namespace, ctrl: str) -> Any:
    """The ``--settings FILE`` of ``args`` (a :class:`uavrig.registry.SettingsFile`) checked to be for
    ``ctrl`` (a registered name or ``file.py:Class``), or None without the flag.

    Raises:
        CLIError: an unreadable or bad file, or a file for another controller.

    """
    path = getattr(args, "settings_file", None)
    if path is None:
        return None
    from uavrig.registry import SettingsFileError, load_settings_file

    cls = check_controller(ctrl)
    try:
        sf = load_settings_file(path)
    except SettingsFileError as exc:
        raise CLIError(f"--settings: {exc}") from None
    if sf.controller not in (ctrl, cls.name):
        raise CLIError(f"--settings {path}: the settings are for '{sf.controller}', not for '{ctrl}'")
    return sf


def with_settings_file(args: argparse.Namespace, ctrl: str, preset: str | None,
                       overrides: Mapping[str, Any] | None) -> tuple[str | None, dict[str, Any]]:
    """``(preset, overrides)`` with ``--settings FILE`` under them: the file's preset unless ``preset`` is given,
    the file's settings with ``overrides`` (``--set``) merged over them.
    """
    from uavrig.registry import merge_settings

    sf = settings_file_arg(args, ctrl)
    if sf is None:
        return preset, dict(overrides or {})
    return (preset if preset is not None else sf.preset), merge_settings(sf.settings, overrides)


def check_controller(spec: str, preset: str | None = None) -> Any:
    """The controller class of ``spec``, its ``preset`` (when given) checked, before any heavy import.

    Raises:
        CLIError: an unknown controller or preset (the message lists the known ones).

    """
    from uavrig.registry import load_controller_class, resolve_settings

    cls = load_controller_class(spec)  # a RegistryError (an input error) names what is available
    if preset is not None:
        resolve_settings(cls, preset)
    return cls


def settings_per_controller(settings: Mapping[str, Any], controllers: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``--set`` of a command running several controllers, split by controller.

    ``controllers`` maps each name given to ``--ctrl`` to its class. A key whose first part is one of
    those names (``lqr.anti_windup``) is that controller's alone; any other key goes to every
    controller that knows it: one that declares it in its ``settings_class``, or, without one, in one
    of its presets.

    Raises:
        CLIError: a key that no controller knows (naming each controller's keys).

    """
    from uavrig.validate import setting_names

    def known(cls: Any) -> set[str]:
        if cls.settings_class is not None:
            return set(setting_names(cls.settings_class))
        return {k for preset in (cls.presets or {}).values() for k in preset}

    out: dict[str, dict[str, Any]] = {name: {} for name in controllers}
    for key, value in settings.items():
        if key in controllers and isinstance(value, Mapping):
            out[key].update(value)
            continue
        takers = [name for name, cls in controllers.items() if key in known(cls)]
        if not takers:
            hint = rig_parameter_hint({key: value})
            keys = "; ".join(f"{name}: {', '.join(sorted(known(cls))) or '(none declared)'}"
                             for name, cls in controllers.items())
            raise CLIError(f"--set {key}: no controller of --ctrl knows this setting (theirs: {keys}); give "
                           f"NAME.{key}=... for one controller" + (f" ({hint})" if hint else ""))
        for name in takers:
            out[name][key] = value
    return out


def _flags_text(flags: Sequence[str]) -> str:
    return "/".join(dict.fromkeys(flags))


def rig_overrides(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    """The rig parameters given on the command line, merged (``--params`` file, then each ``--param``),
    and a text naming where they came from ("" when none were given).

    Each value is checked here (unknown key, not a number, out of range) with the flag or file named.

    Raises:
        CLIError: an unreadable or malformed file, a malformed item or a bad value.

    """
    from uavrig.params import Params, ParamsError

    merged: dict[str, Any] = {}
    sources = []
    base = Params()
    try:
        if getattr(args, "params", None):
            base = Params.from_yaml(args.params)
            merged.update(_file_mapping(Path(args.params)))
            sources.append(f"--params {args.params}")
        items = list(getattr(args, "rig_items", None) or [])
        if items:
            flags = [flag for flag, _ in items]
            given = parse_assignments([text for _, text in items], _flags_text(flags), rig=True)
            base.with_overrides(given, source=_flags_text(flags))
            merged.update(given)
            sources.append(_flags_text(flags) + " " + " ".join(text for _, text in items))
    except ParamsError as exc:
        hint = ""
        if "unknown key" in str(exc) and any(flag == "--set" for flag, _ in (getattr(args, "rig_items", None) or [])):
            hint = (" (here --set gives rig parameters, as --param does; a controller's settings go in a "
                    "settings file: --settings FILE)")
        raise CLIError(f"{exc}{hint}") from None
    return merged, ", ".join(sources)


def _file_mapping(path: Path) -> dict[str, Any]:
    """The mapping of a parameter file already checked by ``Params.from_yaml``."""
    from uavrig.validate import load_yaml

    return dict(load_yaml(path.read_text(encoding="utf-8")) or {})


def rig_params(args: argparse.Namespace) -> Any:
    """The :class:`~uavrig.params.Params` of a model command: Table 1 with ``--params`` and ``--param`` applied."""
    from uavrig.params import Params, hover_problem

    merged, where = rig_overrides(args)
    if not merged:
        return Params()
    p = Params().with_overrides(merged, source="parameters")
    problem = hover_problem(p)
    if problem:
        raise CLIError(f"{where}: thrust_max: {problem}")
    return p


def scenario_with_rig(sc: Any, args: argparse.Namespace) -> Any:
    """``sc`` with the command line's rig parameters applied over its own ``params``, checked by the
    scenario loader (so the same rules hold as for a file: the rig must be able to hover, the start and
    the reference must lie within the travel).
    """
    from uavrig.scenario.schema import ScenarioError

    merged, where = rig_overrides(args)
    if not merged:
        return sc
    try:
        return sc.replace(params={**dict(sc.raw.get("params") or {}), **merged})
    except ScenarioError as exc:
        raise CLIError(f"{exc} (rig parameters from {where})") from None


def rig_parameter_hint(settings: Mapping[str, Any]) -> str:
    """'' or a hint when controller settings name rig parameters ("m1 is a rig parameter: use --param m1=0.6")."""
    from uavrig.params import param_names

    names = set(param_names())
    hits = [(k, v) for k, v in settings.items() if k in names and not isinstance(v, Mapping)]
    if not hits:
        return ""
    keys = ", ".join(k for k, _ in hits)
    verb = "is a rig parameter" if len(hits) == 1 else "are rig parameters"
    return f"{keys} {verb}: use " + " ".join(f"--param {k}={_show(v)}" for k, v in hits)


def _show(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return f"{value:g}"
    return str(value)


# --- after a run -----------------------------------------------------------------------------------------
def deadline_warning(result: Any) -> str:
    """'' or a warning when the controller's median step time exceeded the sample period Ts (a real-time
    loop would then miss most of its deadlines; the simulation itself waits for the controller).
    """
    median = (result.metrics.get("compute_time_ms") or {}).get("median")
    Ts = result.meta.get("Ts")
    if median is None or not Ts or median <= Ts * 1e3:
        return ""
    return (f"controller '{result.meta.get('controller', '?')}': median step time {median:.1f} ms exceeds the "
            f"sample period Ts = {Ts * 1e3:g} ms; on the real rig it would miss most of its deadlines")


def warn(message: str) -> None:
    """Print ``uavrig: warning: message`` on stderr (nothing for an empty message)."""
    import sys

    if message:
        print(f"uavrig: warning: {message}", file=sys.stderr)


def override_tag(overrides: Mapping[str, Mapping[str, Any]]) -> str:
    """A short readable tag of command-line overrides plus a hash of all of them, for a folder name:
    ``{"--set": {"r": 0.5}, "--param": {"m1": 0.6}}`` -> ``"r=0.5_m1=0.6-3f2a9c"`` ("" when there are none).

    The readable part is cut to 40 characters; the hash (of every key and value) keeps two different
    sets of overrides apart even then.
    """
    import hashlib
    import json

    from uavrig.files import slug

    def pairs(prefix: str, d: Mapping[str, Any]) -> list[str]:
        out = []
        for k, v in d.items():
            if isinstance(v, Mapping):
                out += pairs(f"{prefix}{k}.", v)
            else:
                out.append(f"{prefix}{k}={_show(v)}")
        return out

    given = {flag: dict(d) for flag, d in overrides.items() if d}
    if not given:
        return ""
    readable = "_".join(p for d in given.values() for p in pairs("", d))
    readable = slug(readable, empty="")[:40].rstrip("-_")
    digest = hashlib.sha256(json.dumps(given, sort_keys=True, default=str).encode()).hexdigest()[:6]
    return f"{readable}-{digest}" if readable else digest


# --- scenarios and outputs ------------------------------------------------------------------------------
def load_scenario_arg(spec: Any) -> Any:
    """The scenario named or given by ``spec`` (a CLIError with the loader's message otherwise)."""
    from uavrig.scenario.schema import load_scenario

    try:
        return load_scenario(spec)
    except FileNotFoundError as exc:  # (a ScenarioError is an input error: main prints it)
        raise CLIError(str(exc)) from None


def check_output(path: str | Path, kinds: str | Sequence[str] = "file", what: str | None = None) -> Path:
    """Fail at once, before any work, when the output ``path`` could not be written
    (:func:`uavrig.files.check_writable`: its folder, a probe file, the extension for ``kinds``).

    Raises:
        CLIError: one line naming the path and what is wrong.

    """
    from uavrig.files import check_writable

    return check_writable(path, kinds=kinds, what=what)


def check_output_dir(path: str | Path, flag: str = "--out", *, what: str = "output folder", make: bool = True) -> Path:
    """Fail at once, before any work, when ``path`` cannot be used as an output folder: it exists and is
    not a folder, or it cannot be made and written; with ``make=False`` (a folder that appears, complete,
    when the work is done) its parent is checked instead and the folder is not made.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise CLIError(f"{flag} {path}: exists and is not a folder")
    check_output(path if make else path.parent, "folder", what if make else f"{flag} parent folder")
    return path


#: A command's own parser maker and the function that runs what it parses.
ParsedCommand = tuple[Callable[[], argparse.ArgumentParser], Callable[[argparse.Namespace], int]]


def add_word_command(sub: argparse._SubParsersAction, name: str, help: str, description: str | None,  # noqa: A002
                     func: Callable[[argparse.Namespace], int]) -> None:
    """Add a subcommand whose own parsers read every argument after its name (``func`` gets them as ``argv``)."""
    p = sub.add_parser(name, help=help, description=description, add_help=False, prefix_chars="\0")
    p.add_argument("argv", nargs=argparse.REMAINDER)
    p.set_defaults(func=func)


def dispatch_words(argv: Sequence[str], words: Mapping[str, ParsedCommand], default: ParsedCommand) -> int:
    """Run ``words[argv[0]]`` on the rest of argv when the first word is one of them, else ``default`` on all of it."""
    argv = list(argv)
    if argv and argv[0] in words:
        parser, run = words[argv[0]]
        return run(parser().parse_args(argv[1:]))
    parser, run = default
    return run(parser().parse_args(argv))


def one_line_error(exc: Exception) -> CLIError:
    """An error's first line as a CLI error (one line, as every bad input is reported)."""
    from uavrig.validate import one_line

    return CLIError(one_line(str(exc).splitlines() or [str(exc)]))


def check_backend(args: argparse.Namespace) -> None:
    """``--backend`` and ``--address`` of a command that runs sweeps: the address only with Ray, Ray installed."""
    if args.address and args.backend != "ray":
        raise CLIError("--address names a Ray cluster: add --backend ray")
    if args.backend == "ray":
        try:
            import ray  # noqa: F401, PLC0415 - only a Ray run needs it
        except ImportError:
            raise CLIError("--backend ray needs Ray: pip install 'uavrig[cluster]'") from None


def print_report(data: Mapping[str, Any], as_json: bool, folder: Path, markdown: Callable[[Any], str],
                 default: Callable[[Any], Any] | None = None) -> None:
    """A report on stdout: its JSON (``default`` for values JSON lacks), or its ``markdown`` and the files written."""
    import json

    if as_json:
        print(json.dumps(data, indent=2, default=default))
        return
    sys.stdout.write(markdown(data))
    print(f"\nwritten to {folder}: " + ", ".join(Path(f).name for f in data.get("files", [])))


def render_error(exc: Exception) -> CLIError:
    """A rendering failure as a one-line CLI error (backend and path errors keep their own message)."""
    from uavrig.files import OutputPathError
    from uavrig.render.frames import RenderBackendError

    plain = isinstance(exc, RenderBackendError | OutputPathError)
    return CLIError(str(exc) if plain else f"video rendering failed: {exc}")


__all__ = [
    "add_word_command", "dispatch_words", "one_line_error", "ParsedCommand", "check_backend", "print_report",
    "CLIError", "ControllerRaised", "MAX_SIZE", "size_arg", "fps_arg", "positive_float", "out_arg", "out_path_arg",
    "add_video_options", "video_settings", "render_settings_from", "parse_assignments", "add_rig_options",
    "add_settings_option", "add_controller_options", "check_controller", "settings_per_controller", "CTRL_HELP",
    "LINEAR_CTRL_HELP",
    "rig_overrides", "rig_params", "scenario_with_rig", "rig_parameter_hint", "load_scenario_arg",
    "check_output", "check_output_dir", "render_error", "deadline_warning", "warn", "override_tag",
]
