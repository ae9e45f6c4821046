"""The closed loop: the MuJoCo plant at its fine physics step, the controller at Ts with a zero-order
hold in between.

Each sample k (t_k = k Ts):

1. read the true state and outputs; the sensor model (noise from the run's one seeded
   ``np.random.Generator``, then quantization) gives the measurement y_k;
2. a controller that asks for it (``wants_true_state = True``, a study set-up) gets
   ``observe_true_state(x_k)`` first; then ``u_k = controller.step(t_k, y_k)``, timed with
   ``time.perf_counter``, and ``controller.info()`` is logged;
3. ``Plant.apply(u_k)`` mixes to the motors and clips each to 0..thrust_max (counted); the applied input
   is held for Ts = n physics steps, during which load disturbances act through MuJoCo's
   ``xfrc_applied`` and the true state is logged on a fine grid (every 10 ms at most).

A run ends early when it diverges: the plant's DivergenceError, a non-finite input, or a state far
outside the rig (|theta| or |phi| beyond half a turn, a rate beyond 50 m/s or rad/s, a position
0.5 m beyond the travel limits), checked once per sample. The result then
holds the samples up to that point and says so: ``meta["complete"] = False``, ``end_reason =
"diverged"``, ``message`` saying what happened, and ``metrics["diverged"] = True``.
"""

from __future__ import annotations

import inspect
import math
import sys
import time
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from uavrig import __version__, coords, metrics
from uavrig.controller import Controller, DesignModel, StepInfo
from uavrig.linearize import linearize
from uavrig.plant import DivergenceError, Plant
from uavrig.registry import (
    RegistryError,
    is_file_spec,
    load_controller_class,
    merge_settings,
    registered,
    resolve_settings,
)
from uavrig.results import RunResult, to_jsonable
from uavrig.scenario import Scenario, load_scenario

FINE_INTERVAL = 0.01  # [s] the fine log is at least this dense
FAR_ANGLE = math.pi  # [rad] |theta| or |phi| beyond half a turn: the rig has toppled
FAR_RATE = 50.0  # [m/s, rad/s] no physical motion of this rig is that fast
FAR_TRAVEL = 0.5  # [m] beyond the travel limits by this much: the limits have been broken through
TRUTH_LABEL = "truth (study only)"


class ControllerSetupError(ValueError):
    """The controller refused its settings (or could not be designed); the message names it and its preset."""


class ControllerContractError(TypeError):
    """The controller broke the plugin interface (docs/plugins.md), e.g. step() returned the wrong shape."""


class _Progress:
    """A one-line progress display on stderr (only when enabled)."""

    def __init__(self, enabled: bool, label: str, total: int) -> None:
        self.enabled = enabled
        self.label = label
        self.total = max(total, 1)
        self.last = -1.0
        self.t0 = time.perf_counter()

    def update(self, k: int, t: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.2 and k < self.total:
            return
        self.last = now
        frac = k / self.total
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t = {t:6.2f} s  ({now - self.t0:.1f} s)")
        sys.stderr.flush()

    def done(self, note: str = "") -> None:
        if self.enabled:
            sys.stderr.write(f"\r{self.label} done in {time.perf_counter() - self.t0:.1f} s{note}\033[K\n")
            sys.stderr.flush()


def make_plant(scenario: Scenario) -> Plant:
    """The MuJoCo plant for the scenario's parameters, physics step and integrator (rig only, no scene)."""
    return Plant(scenario.params, timestep=scenario.physics_timestep, integrator=scenario.integrator, scene=False)


def make_design(scenario: Scenario) -> DesignModel:
    """The design model for the scenario's parameters: MuJoCo linearization about hover at Ts.

    Built from the same Params object as the plant, so a parameter override (a heavier load) is seen
    by both.
    """
    return DesignModel(params=scenario.params, linear=linearize(scenario.params, Ts=scenario.Ts), Ts=scenario.Ts)


def _controller_name(spec: str | type[Controller], cls: type[Controller]) -> str:
    if isinstance(spec, str) and not is_file_spec(spec):
        return spec
    return cls.name or cls.__name__


def _estimator_label(ctrl: Controller, truth: bool) -> str:
    if truth:
        return TRUTH_LABEL
    label = getattr(ctrl, "estimator_label", None)
    return str(label) if label else "controller's own, from the measured outputs"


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


def run(
    scenario: Scenario | str,
    controller: str | type[Controller],
    *,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    progress: bool = False,
) -> RunResult:
    """Run a scenario in closed loop with a controller.

    Args:
        scenario: A Scenario, or a built-in scenario name or YAML path.
        controller: A registered name, ``path/to/file.py:ClassName``, or a Controller subclass.
        preset: Controller preset; otherwise the scenario's choice for this controller, otherwise the
            controller's default preset.
        overrides: Settings replacing the preset's (applied over the scenario's settings, if any).
        progress: Show a progress line on stderr.

    Returns:
        The run's result with metrics; check ``result.complete`` / ``result.metrics["diverged"]``.

    """
    sc, cls, name, preset_name, settings = resolve(scenario, controller, preset=preset, overrides=overrides)
    plant = make_plant(sc)
    design = make_design(sc)
    try:
        ctrl = cls(design, settings)
    except (ValueError, TypeError, KeyError, ArithmeticError) as exc:  # bad settings, or a failed design
        sources = [f"preset '{preset_name}'"] if preset_name else []
        key = next((k for k in (name, cls.name) if k and sc.choice(k).settings), None)
        if key is not None:
            sources.append(f"{sc.source}: controllers.{key}.settings")
        if overrides:
            sources.append("--set / overrides")
        label = f"controller '{name}'" + (f" ({', '.join(sources)})" if sources else "")
        raise ControllerSetupError(f"{label}: {exc}") from exc
    try:
        ctrl.reset(sc.reference)
        truth = bool(getattr(ctrl, "wants_true_state", False))
        if truth and not callable(getattr(ctrl, "observe_true_state", None)):
            raise ControllerContractError(
                f"controller '{name}' sets wants_true_state but has no observe_true_state(x) method")
        return _loop(sc, plant, design, ctrl, name=name, spec=controller, preset=preset_name, settings=settings,
                     truth=truth, progress=progress)
    finally:
        ctrl.close()


def _loop(
    sc: Scenario,
    plant: Plant,
    design: DesignModel,
    ctrl: Controller,
    *,
    name: str,
    spec: Any,
    preset: str,
    settings: Mapping[str, Any],
    truth: bool,
    progress: bool,
) -> RunResult:
    rng = np.random.default_rng(sc.seed)
    Ts, dt, n_sub, K = sc.Ts, plant.timestep, sc.substeps, sc.n_steps
    stride = max(d for d in range(1, n_sub + 1) if n_sub % d == 0 and d * dt <= FINE_INTERVAL + 1e-12)
    travel = sc.params.travel
    # load pushes on the physics-step grid: [first step, end step) and the force
    spans = [(int(round(d.t / dt)), int(round((d.t + d.duration) / dt)), np.array(d.force)) for d in sc.disturbances]
    edge_set = {n for s in spans for n in s[:2]}
    edges = sorted(edge_set)

    def force_at(n: int) -> np.ndarray | None:
        f = sum((s[2] for s in spans if s[0] <= n < s[1]), np.zeros(2))
        return f if np.any(f) else None

    plant.reset(np.array(sc.x0))
    log: dict[str, list[Any]] = {k: [] for k in ("t", "x", "y", "x_hat", "x_int", "reference", "u_cmd",
                                                  "u_applied", "motors", "compute_time", "status", "saturated")}
    infos: list[dict[str, float]] = []
    t_fine: list[float] = [0.0]
    x_fine: list[np.ndarray] = [plant.state()]
    r_fine: list[np.ndarray] = []
    end_reason, message = "completed", ""
    nan8, nan2 = np.full(coords.NX, np.nan), np.full(2, np.nan)
    bar = _Progress(progress, f"{sc.name} / {name}{'/' + preset if preset else ''}", K)

    for k in range(K):
        t = round(k * Ts, 12)  # no round-off tails in logs and metrics (0.15, not 0.15000000000000002)
        x = plant.state()
        y = sc.sensors.measure(plant.measure(), rng)
        r = np.asarray(sc.reference(t), dtype=float)
        if k == 0:
            r_fine.append(r)
        if truth:
            ctrl.observe_true_state(x.copy())  # type: ignore[attr-defined]
        t0 = time.perf_counter()
        u_raw = ctrl.step(t, y.copy())
        elapsed = time.perf_counter() - t0
        info: StepInfo = ctrl.info()
        u = np.asarray(u_raw, dtype=float)
        if u.shape != (coords.NU,):
            raise ControllerContractError(
                f"controller '{name}': step() returned an input of shape {u.shape}, expected (2,) [T, M]")
        clips_before = plant.events.motor_clips
        u_app = plant.apply(u) if np.all(np.isfinite(u)) else None  # a non-finite input ends the run below
        log["t"].append(t)
        log["x"].append(x)
        log["y"].append(y)
        log["x_hat"].append(nan8 if info.x_hat is None else np.asarray(info.x_hat, float).reshape(coords.NX))
        log["x_int"].append(nan2 if info.x_int is None else np.asarray(info.x_int, float).reshape(2))
        log["reference"].append(r)
        log["u_cmd"].append(u)
        log["u_applied"].append(nan2 if u_app is None else u_app)
        log["motors"].append(nan2 if u_app is None else plant.motors)
        log["compute_time"].append(elapsed)
        log["status"].append(getattr(info.status, "value", str(info.status)))
        log["saturated"].append(plant.events.motor_clips > clips_before)
        infos.append({str(key): float(v) for key, v in info.values.items()})
        if u_app is None:
            end_reason = "diverged"
            message = f"controller returned a non-finite input u = {u.tolist()} at t = {t:.3f} s"
            break

        try:
            n0 = k * n_sub
            for j in range(n_sub // stride):
                a, b = n0 + j * stride, n0 + (j + 1) * stride
                cuts = [e for e in edges if a < e < b] + [b]
                for c in cuts:
                    if a in edge_set:  # the force changes only at an edge and is held by the plant
                        plant.set_load_force(force_at(a))
                    plant.step(c - a)
                    a = c
                t_fine.append(round(b * dt, 12))
                x_fine.append(plant.state())
                r_fine.append(r)
        except DivergenceError as exc:
            end_reason, message = "diverged", str(exc)
            break
        xs = x_fine[-1]
        far = _far_outside(xs, travel)
        if far:
            end_reason = "diverged"
            message = f"state far outside the rig at t = {t_fine[-1]:.3f} s: {far}"
            break
        bar.update(k + 1, t_fine[-1])
    bar.done("" if end_reason == "completed" else f" ({end_reason}: {message})")

    n = len(log["t"])
    keys = sorted({key for d in infos for key in d})
    values = {key: np.array([d.get(key, np.nan) for d in infos], dtype=float) for key in keys}

    def arr(key: str, width: int) -> np.ndarray:
        return np.array(log[key], dtype=float).reshape(n, width)

    ev = plant.events
    meta = {
        "scenario": sc.name,
        "scenario_source": sc.source,
        "scenario_data": to_jsonable(sc.raw),
        "controller": name,
        "controller_spec": spec if isinstance(spec, str) else f"{spec.__module__}:{spec.__qualname__}",
        "controller_class": f"{type(ctrl).__module__}:{type(ctrl).__qualname__}",
        "preset": preset,
        "settings": to_jsonable(settings),
        "params": sc.params.to_dict(),
        "Ts": Ts,
        "physics_timestep": dt,
        "integrator": sc.integrator,
        "seed": sc.seed,
        "estimator": _estimator_label(ctrl, truth),
        "linearization": design.linear.source,
        "complete": end_reason == "completed",
        "end_reason": end_reason,
        "message": message,
        "duration": sc.duration,
        "events": {
            "motor_clips": ev.motor_clips,
            "limit_steps": ev.limit_steps,
            "limit_joints": sorted(ev.limit_joints),
            "first_limit_time": ev.first_limit_time,
            "warnings": dict(ev.warnings),
        },
        "uavrig_version": __version__,
    }
    result = RunResult(
        t=np.array(log["t"], dtype=float),
        x=arr("x", coords.NX),
        y=arr("y", coords.NY),
        x_hat=arr("x_hat", coords.NX),
        x_int=arr("x_int", 2),
        reference=arr("reference", 2),
        u_cmd=arr("u_cmd", coords.NU),
        u_applied=arr("u_applied", coords.NU),
        motors=arr("motors", 2),
        compute_time=np.array(log["compute_time"], dtype=float),
        status=np.array(log["status"], dtype=str),
        saturated=np.array(log["saturated"], dtype=bool),
        t_fine=np.array(t_fine, dtype=float),
        x_fine=np.array(x_fine, dtype=float).reshape(len(x_fine), coords.NX),
        reference_fine=np.array(r_fine, dtype=float).reshape(len(r_fine), 2),
        values=values,
        meta=meta,
    )
    result.metrics = metrics.compute(result)
    return result


def _far_outside(x: np.ndarray, travel: float) -> str:
    """'' when the state is plausible, otherwise what is wrong with it."""
    if not np.all(np.isfinite(x)):
        return "non-finite state"
    if abs(x[2]) > FAR_ANGLE or abs(x[3]) > FAR_ANGLE:
        return f"theta = {x[2]:.2f} rad, phi = {x[3]:.2f} rad (beyond half a turn)"
    if np.any(np.abs(x[4:]) > FAR_RATE):
        return f"rates {np.round(x[4:], 1).tolist()} beyond {FAR_RATE:g}"
    if abs(x[0]) > travel + FAR_TRAVEL or abs(x[1]) > travel + FAR_TRAVEL:
        return f"position ({x[0]:.2f}, {x[1]:.2f}) m far beyond the travel of +-{travel:g} m"
    return ""


__all__ = ["run", "resolve", "make_plant", "make_design"]
