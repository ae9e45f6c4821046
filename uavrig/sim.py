"""The closed loop: a controller at Ts driving the rig (:class:`uavrig.rig.Rig`: the MuJoCo plant at its
fine physics step, sensors, disturbances, logs), with a zero-order hold in between.

This module is the controller side; the plant side is the rig. Each sample k (t_k = k Ts):

1. the rig gives the measurement y_k (the sensor model, noise from the run's one seeded
   ``np.random.Generator``, then quantization);
2. a controller that asks for it (``wants_true_state = True``, a study set-up) gets
   ``observe_true_state(x_k)`` first; then ``u_k = controller.step(t_k, y_k)``, timed with
   ``time.perf_counter``, and ``controller.info()`` is logged; the input must be two numbers;
3. ``rig.advance(u_k)``: the mixer and motor clip (counted), the input held for Ts = n physics steps
   while load disturbances act and the true state is logged on a fine grid (every 10 ms at most).

A run ends early when it diverges: the plant's DivergenceError, a non-finite input, or a state far
outside the rig (|theta| or |phi| beyond half a turn, a rate beyond 50 m/s or rad/s, a position
0.5 m beyond the travel limits), checked once per sample. The result then
holds the samples up to that point and says so: ``meta["complete"] = False``, ``end_reason =
"diverged"``, ``message`` saying what happened, and ``metrics["diverged"] = True``.

A controller that raises in ``__init__`` (other than refusing its settings, which raises
:class:`ControllerSetupError`), ``reset``, ``observe_true_state``, ``step`` or ``info``, or whose
``step`` returns something that is not two numbers, ends the run the same way with ``end_reason =
"controller_error"``: the samples before it, ``message`` one line naming the controller, the method,
the time and the exception, and ``meta["exception"]`` = {``type``, ``message``, ``phase``, ``t``,
``traceback``}.
"""

from __future__ import annotations

import inspect
import time
import traceback
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from uavrig import coords
from uavrig.controller import DEFAULT_ESTIMATOR_LABEL, TRUTH_LABEL, Controller, DesignModel, StepInfo
from uavrig.errors import InputError
from uavrig.progress import Progress
from uavrig.realism.rig import make_rig
from uavrig.registry import (
    RegistryError,
    build_controller,
    is_file_spec,
    load_controller_class,
    merge_settings,
    registered,
    resolve_settings,
)
from uavrig.results.run import RunResult, to_jsonable
from uavrig.rig import Rig
from uavrig.scenario.schema import Scenario, load_scenario


class ControllerSetupError(InputError, ValueError):
    """The controller refused its settings (or could not be designed); the message names it and its preset."""


class ControllerContractError(InputError, TypeError):
    """The controller broke the plugin interface (docs/plugins.md), e.g. step() returned the wrong shape."""


def make_design(scenario: Scenario) -> DesignModel:
    """The design model for the scenario's parameters: MuJoCo linearization about hover at Ts.

    Built from the same Params object as the plant, so a parameter override (a heavier load) is seen
    by both.
    """
    from uavrig.model.linearize import linearize  # here: python-control takes seconds to import, a bad input needs none
    from uavrig.realism.rig import realism_of

    # the analytic plant's scenarios are designed on the analytic model (MuJoCo cannot hold its errata)
    source = "analytic" if scenario.plant == "analytic" else "mujoco"
    rz = realism_of(scenario)
    latency = {"motor_tau": rz.motor_tau, "command_delay": rz.command_delay,
               "measurement_delay": rz.measurement_delay}
    return DesignModel(params=scenario.params, linear=linearize(scenario.params, Ts=scenario.Ts, source=source),
                       Ts=scenario.Ts, latency=latency)


def _controller_name(spec: str | type[Controller], cls: type[Controller]) -> str:
    if isinstance(spec, str) and not is_file_spec(spec):
        return spec
    return cls.name or cls.__name__


def _estimator_label(ctrl: Controller | None, truth: bool) -> str:
    if truth:
        return TRUTH_LABEL
    label = ctrl.estimator_label if ctrl is not None else ""
    return str(label) if label else DEFAULT_ESTIMATOR_LABEL


def _warn_unknown_choices(sc: Scenario, running: set[str]) -> None:
    """Warn about ``controllers:`` keys that name no registered controller (a typo is otherwise silent)."""
    known = set(registered()) | {n for n in running if n}
    for key in sc.controllers:
        if key not in known:
            warnings.warn(
                f"{sc.source}: controllers.{key}: no controller of that name is registered "
                f"(registered: {', '.join(sorted(registered()))}); its choices apply to no run",
                UserWarning,
                stacklevel=3,
            )


def resolve(
    scenario: Scenario | str,
    controller: str | type[Controller],
    *,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> tuple[Scenario, type[Controller], str, str, dict[str, Any]]:
    """What :func:`run` would use, without running: (scenario, controller class, controller name,
    preset name, merged settings).

    The controller name is the registered name, or the class's ``name`` for a file or a class. The
    preset is ``preset`` if given, else the scenario's choice for this controller, else the
    controller's default; the settings are that preset's, with the scenario's settings and then
    ``overrides`` applied.
    """
    sc = load_scenario(scenario)
    cls = controller if inspect.isclass(controller) else load_controller_class(controller)
    name = _controller_name(controller, cls)
    _warn_unknown_choices(sc, {name, cls.name})
    key = name
    choice = sc.choice(name)
    if choice.preset is None and not choice.settings and cls.name and cls.name != name:
        key, choice = cls.name, sc.choice(cls.name)
    try:
        preset_name, settings = resolve_settings(
            cls, preset if preset is not None else choice.preset, merge_settings(choice.settings, overrides)
        )
    except RegistryError as exc:
        if preset is None and choice.preset is not None:  # the preset came from the scenario file
            raise RegistryError(f"{sc.source}: controllers.{key}.preset: {exc}") from exc
        raise
    return sc, cls, name, preset_name, settings


def provenance_stamp(sc: Scenario, cls: type[Controller], *, name: str, spec: Any, preset: str,
                     settings: Mapping[str, Any]) -> dict[str, Any]:
    """``{"fingerprint": ..., "fingerprint_parts": {...}}`` of a resolved run (see :mod:`uavrig.results.provenance`)."""
    from uavrig.results import provenance

    return provenance.stamp_resolved(sc, cls, name=name, spec=spec, preset=preset, settings=settings)


def run_description(
    scenario: Scenario | str, controller: str | type[Controller], *, preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The canonical data of a run's fingerprint (see :func:`run_fingerprint`), before hashing."""
    from uavrig.results import provenance

    sc, cls, name, preset_name, settings = resolve(scenario, controller, preset=preset, overrides=overrides)
    return provenance.describe_resolved(sc, cls, name=name, spec=controller, preset=preset_name, settings=settings)


def run_fingerprint(
    scenario: Scenario | str, controller: str | type[Controller], *, preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> str:
    """Fingerprint (SHA-256 hex) of everything that decides a run of ``controller`` on ``scenario``
    (:mod:`uavrig.results.provenance`); arguments as for :func:`run`, whose result stores the same value in
    ``meta["fingerprint"]``. Equal fingerprints compute the same result (up to wall-clock timings);
    a change of the scenario (any field, the seed included), the preset, a setting, a parameter,
    uavrig's code, a plugin's file or a library version changes it.
    """
    sc, cls, name, preset_name, settings = resolve(scenario, controller, preset=preset, overrides=overrides)
    return provenance_stamp(sc, cls, name=name, spec=controller, preset=preset_name, settings=settings)["fingerprint"]


def run(
    scenario: Scenario | str,
    controller: str | type[Controller],
    *,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    progress: bool = False,
    overrides_from: str = "--set / overrides",
) -> RunResult:
    """Run a scenario in closed loop with a controller.

    Args:
        scenario: A Scenario, or a built-in scenario name or YAML path.
        controller: A registered name, ``path/to/file.py:ClassName``, or a Controller subclass.
        preset: Controller preset; otherwise the scenario's choice for this controller, otherwise the
            controller's default preset.
        overrides: Settings replacing the preset's (applied over the scenario's settings, if any).
        progress: Show a progress line on stderr.
        overrides_from: Where the overrides came from, as a refusal of them names it.

    Returns:
        The run's result with metrics; check ``result.complete`` / ``result.metrics["diverged"]``; a
        controller that raised or broke the plugin contract gives the partial run with
        ``meta["end_reason"] = "controller_error"`` and ``meta["exception"]``.

    Raises:
        ControllerSetupError: when the controller refused its settings (ValueError, TypeError,
            KeyError or ArithmeticError from its constructor).

    """
    sc, cls, name, preset_name, settings = resolve(scenario, controller, preset=preset, overrides=overrides)

    def setup_error(exc: Exception) -> ControllerSetupError:
        sources = [f"preset '{preset_name}'"] if preset_name else []
        key = next((k for k in (name, cls.name) if k and sc.choice(k).settings), None)
        if key is not None:
            sources.append(f"{sc.source}: controllers.{key}.settings")
        if overrides:
            sources.append(overrides_from)
        label = f"controller '{name}'" + (f" ({', '.join(sources)})" if sources else "")
        return ControllerSetupError(f"{label}: {exc}")

    try:  # the settings are checked before the plant and the design are built (a second to save)
        cls.check_settings(settings, Ts=sc.Ts)
    except (ValueError, TypeError, KeyError) as exc:
        raise setup_error(exc) from exc
    stamp = provenance_stamp(sc, cls, name=name, spec=controller, preset=preset_name, settings=settings)
    rig = make_rig(sc)  # a plain Rig unless the scenario models the real rig (uavrig.realism.rig)
    design = make_design(sc)
    meta: dict[str, Any] = {
        "controller": name,
        "controller_spec": controller if isinstance(controller, str)
        else f"{controller.__module__}:{controller.__qualname__}",
        "controller_class": f"{cls.__module__}:{cls.__qualname__}",
        "preset": preset_name,
        "settings": to_jsonable(settings),
        "estimator": _estimator_label(None, False),
        "linearization": design.linear.source,
        **stamp,  # what decided the run (uavrig.results.provenance), for reuse checks
    }
    try:
        ctrl = build_controller(cls, design, preset=preset_name, settings=settings)
    except (ValueError, TypeError, KeyError, ArithmeticError) as exc:  # bad settings, or a failed design
        raise setup_error(exc) from exc
    except Exception as exc:  # noqa: BLE001 - any other failure of a plugin is reported, not propagated
        _controller_error(rig, meta, name, "__init__()", exc)
        return rig.result(meta)
    meta["controller_class"] = f"{type(ctrl).__module__}:{type(ctrl).__qualname__}"
    try:
        try:
            ctrl.reset(sc.reference)
            truth = bool(ctrl.wants_true_state)
            if truth and not type(ctrl).implements("observe_true_state"):
                raise ControllerContractError(
                    f"controller '{name}' sets wants_true_state but has no observe_true_state(x) method")
        except Exception as exc:  # noqa: BLE001
            _controller_error(rig, meta, name, "reset()", exc)
            return rig.result(meta)
        meta["estimator"] = _estimator_label(ctrl, truth)
        drive(rig, ctrl, meta, name=name, label=f"{sc.name} / {name}{'/' + preset_name if preset_name else ''}",
              truth=truth, progress=progress)
        return rig.result(meta)
    finally:
        ctrl.close()


def drive(rig: Rig, ctrl: Controller, meta: dict[str, Any], *, name: str, label: str = "", truth: bool = False,
          progress: bool = False) -> None:
    """The controller side of the loop: one timed ``step`` per sample on ``rig`` until the run ends.

    Args:
        rig: A rig at its first sample (just built or reset).
        ctrl: A controller, already ``reset`` with the reference.
        meta: The run's meta; a controller error adds ``exception`` here.
        name: The controller's name, for messages.
        label: The progress line's label.
        truth: Give the controller the true state first (``observe_true_state``) each sample.
        progress: Show a progress line on stderr.

    A controller that raises, or whose step returns something that is not two numbers, ends the run
    (:meth:`Rig.stop` with ``"controller_error"``).
    """
    bar = Progress(rig.n_steps, label, unit="step", enabled=progress)
    perf = time.perf_counter
    y = rig.measurement
    while True:
        t = rig.t
        phase = "step()"
        try:
            if truth:
                phase = "observe_true_state()"
                ctrl.observe_true_state(rig.true_state)
                phase = "step()"
            t0 = perf()
            u_raw = ctrl.step(t, y)
            elapsed = perf() - t0
            phase = "info()"
            info: StepInfo = ctrl.info()
            phase = "step()"
            u = np.asarray(u_raw, dtype=float)
            if u.shape != (coords.NU,):
                raise ControllerContractError(
                    f"controller '{name}': step() returned an input of shape {u.shape}, expected (2,) [T, M]")
        except Exception as exc:  # noqa: BLE001 - the partial run is the result
            _controller_error(rig, meta, name, phase, exc)
            break
        out = rig.advance(u, info=info, compute_time=elapsed)
        if out.done:
            break
        y = rig.measurement
        if progress:
            bar.update(rig.k, t=f"{rig.t:.2f} s")
    if rig.end_reason != "completed":
        bar.note(f"{rig.end_reason}: {rig.message}")
    bar.close()


def _controller_error(rig: Rig, meta: dict[str, Any], name: str, phase: str, exc: BaseException) -> None:
    """End the run as ``controller_error``: what was raised, where, and its traceback, in meta."""
    when = f" at t = {rig.t:.3f} s" if phase not in ("__init__()", "reset()") else ""
    text = str(exc).strip() or "(no message)"
    rig.stop("controller_error", f"controller '{name}' raised {type(exc).__name__} in {phase}{when}: {text}")
    meta["exception"] = {
        "type": type(exc).__name__,
        "message": str(exc),
        "phase": phase,
        "t": None if when == "" else rig.t,
        "traceback": "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
    }


__all__ = ["run", "drive", "resolve", "make_design", "run_fingerprint", "run_description"]
