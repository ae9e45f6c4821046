"""The virtual lab: the identification experiments of the rig, run on the MuJoCo plant.

Locked joints are removed from a spec built by :func:`uavrig.model.plant.build_spec` (the body is welded to
its parent at the held value), so a locked joint is exactly still, as on a rig with the joint pinned.
The outputs go through the rig's sensor model (noise, the encoders' quantization), and each run
writes the data CSV and its experiment YAML (:mod:`uavrig.identify.data`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from uavrig import coords
from uavrig.coords import OUTPUT_NAMES
from uavrig.errors import InputError
from uavrig.identify.data import Dataset, locked_note, write_csv, write_experiment
from uavrig.model.plant import DEFAULT_TIMESTEP, INTEGRATORS, build_spec
from uavrig.params import Params, param_names
from uavrig.realism.sensors import ENCODER_RESOLUTIONS, SensorModel

#: Sensor noise of the virtual lab (the standard deviation per output, m or rad), beside the encoders'
#: quantization: half a millimetre on x and y, 2 mrad on the angles (the noisy built-in scenario's values).
LAB_NOISE: dict[str, float] = {"x": 5e-4, "y": 5e-4, "theta": 2e-3, "phi": 2e-3}


class LabError(InputError, ValueError):
    """An experiment name or setting is not valid (the message names it)."""


@dataclass(frozen=True)
class Experiment:
    """A built-in experiment.

    Attributes:
        name: Its name on the command line.
        description: One line on what it does and what it identifies.
        locked: Joint -> held value (settings may change the values; see ``locked_from``).
        settings: Default settings (numbers), each changeable with ``--set``.
        fit_hint: Parameters this experiment identifies (used in the docs and ``uavrig experiment --list``).

    """

    name: str
    description: str
    settings: Mapping[str, float]
    fit_hint: tuple[str, ...]
    locked: Callable[[Mapping[str, float]], dict[str, float]]
    start: Callable[[Mapping[str, float], Params], np.ndarray]
    input: Callable[[Mapping[str, float], Params], Callable[[float], np.ndarray]]


def _const(u: np.ndarray) -> Callable[[float], np.ndarray]:
    return lambda t: u


def _drag_x_input(s: Mapping[str, float], p: Params) -> Callable[[float], np.ndarray]:
    return _const(np.array([s["thrust"], 0.0]))


def _drag_y_input(s: Mapping[str, float], p: Params) -> Callable[[float], np.ndarray]:
    return _const(np.array([p.hover_thrust + s["excess_thrust"], 0.0]))


def _x0(**q: float) -> np.ndarray:
    x = np.zeros(8)
    for k, v in q.items():
        x[OUTPUT_NAMES.index(k)] = v
    return x


_COMMON = {"duration": 20.0, "dt": 0.01}

EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "pendulum-decay",
            "x, y, theta locked; the pendulum released from phi0 and left to swing (c_phi, l, I_S1)",
            {**_COMMON, "phi0": 0.4},
            ("c_phi",),
            lambda s: {"x": 0.0, "y": 0.0, "theta": 0.0},
            lambda s, p: _x0(phi=s["phi0"]),
            lambda s, p: _const(np.zeros(2)),
        ),
        Experiment(
            "quad-decay",
            "x, y locked; the quadrotor (motors off) released from theta0 with the pendulum hanging "
            "(c_theta, I_S2, a2)",
            {**_COMMON, "duration": 15.0, "theta0": 0.3, "phi0": 0.0},
            ("c_theta", "I_S2"),
            lambda s: {"x": 0.0, "y": 0.0},
            lambda s, p: _x0(theta=s["theta0"], phi=s["phi0"]),
            lambda s, p: _const(np.zeros(2)),
        ),
        Experiment(
            "drag-x",
            "y, theta (tilted by 'tilt' degrees) and phi (the load hanging straight) locked; a constant "
            "thrust pulls the trolley along the rail from x0 towards -x (c_x)",
            {**_COMMON, "duration": 8.0, "tilt": 18.5, "thrust": 0.4, "x0": 0.9},
            ("c_x",),
            lambda s: {"y": 0.0, "theta": math.radians(s["tilt"]), "phi": 0.0},
            lambda s, p: _x0(x=s["x0"], theta=math.radians(s["tilt"])),
            _drag_x_input,
        ),
        Experiment(
            "drag-y",
            "x, theta, phi locked; a constant thrust 'excess_thrust' above hover lifts the trolley from y0 "
            "(c_y; the masses only as m1 + m2 + m3)",
            {**_COMMON, "duration": 8.0, "excess_thrust": 0.06, "y0": -0.9},
            ("c_y",),
            lambda s: {"x": 0.0, "theta": 0.0, "phi": 0.0},
            lambda s, p: _x0(y=s["y0"]),
            _drag_y_input,
        ),
    )
}
SENSOR_SETTINGS = ("noise_x", "noise_y", "noise_theta", "noise_phi", "quantization")

#: The unit of every experiment setting, as ``uavrig experiment --list`` shows it ("" for a plain number:
#: the ESC command on the servo scale 0..180, a count or an on/off flag). SI and radians throughout, but
#: drag-x's ``tilt``, which is in degrees (as it is set on the rig's protractor).
SETTING_UNITS: dict[str, str] = {
    "duration": "s", "dt": "s", "phi0": "rad", "theta0": "rad", "tilt": "deg", "thrust": "N", "x0": "m",
    "y0": "m", "excess_thrust": "N", "ref_amp": "m", "ref_period": "s", "thrust_amp": "N", "torque_amp": "N m",
    "prbs_period": "s", "cmd_start": "", "cmd_stop": "", "cmd_step": "", "hold": "s", "noise_thrust": "N",
    "scale_resolution": "N", "quantization": "", "noise_x": "m", "noise_y": "m", "noise_theta": "rad",
    "noise_phi": "rad",
}

#: The excitation experiment: every joint free, the rig stabilized by the LQR (its default preset), random
#: steps of +-ref_amp on the x and y references every ref_period s, and a PRBS of +-thrust_amp [N] and
#: +-torque_amp [N m] added to the controller's command, switching every prbs_period s.
EXCITATION_SETTINGS: dict[str, float] = {"duration": 60.0, "dt": 0.05, "ref_amp": 0.1, "ref_period": 5.0,
                                         "thrust_amp": 0.5, "torque_amp": 0.03, "prbs_period": 0.2}
EXCITATION_DESCRIPTION = ("all joints free, stabilized by the LQR; random reference steps and a PRBS on the input "
                          "(every parameter the model has, dampings and inertias best)")

#: The thrust stand (not a rig experiment: one motor on a scale). Its truth is a quadratic map in the
#: thesis's eq. 18 form, T[kgf] = thrust_a c^2 + thrust_b c + thrust_d, evaluated by uavrig.realism.actuators.
THRUST_STAND_SETTINGS: dict[str, float] = {
    "cmd_start": 35.0, "cmd_stop": 145.0, "cmd_step": 5.0, "hold": 2.0, "dt": 0.1,
    "noise_thrust": 0.02, "scale_resolution": 0.001 * 9.80665, "quantization": 1.0,
}
THRUST_COEFFICIENTS: tuple[str, ...] = ("thrust_a", "thrust_b", "thrust_d")
THRUST_STAND_DESCRIPTION = ("one motor on a scale: the ESC command stepped from cmd_start to cmd_stop, held 'hold' s "
                            "per step, the static thrust read every dt (noise_thrust [N], 1 g scale steps) "
                            "(the thrust map)")


def experiment_names() -> list[str]:
    """Names of the built-in experiments on the rig (the thrust stand is :func:`run_thrust_stand`)."""
    return list(EXPERIMENTS)


def _set_number(key: str, value: Any) -> float:
    """A ``--set`` value as a float: a finite number (a bool is not one, but for ``quantization``: on or off)."""
    if key == "quantization" and isinstance(value, bool):
        return float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise LabError(f"--set {key}: expected a finite number, got {value!r}")
    return float(value)


def thrust_stand_settings(values: Mapping[str, Any]) -> tuple[dict[str, float], tuple[float, float, float]]:
    """Check ``--set`` values of the thrust stand: (settings, the true coefficients a, b, d in kgf)."""
    from uavrig.realism.actuators import EQ18_COEFFICIENTS

    settings = dict(THRUST_STAND_SETTINGS)
    coef = dict(zip(THRUST_COEFFICIENTS, EQ18_COEFFICIENTS, strict=True))
    for key, value in values.items():
        number = _set_number(key, value)
        if key in settings:
            settings[key] = number
        elif key in coef:
            coef[key] = number
        else:
            raise LabError(f"--set {key}: not a setting of 'thrust-stand' ({', '.join([*settings, *coef])})")
    steps = (settings["cmd_stop"] - settings["cmd_start"]) / max(settings["cmd_step"], 1e-12)
    if steps * settings["hold"] / max(settings["dt"], 1e-12) > 1e6:
        raise LabError("--set: more than a million thrust readings")
    if not (settings["cmd_step"] > 0 and settings["cmd_stop"] > settings["cmd_start"] and settings["hold"] > 0
            and 0 < settings["dt"] <= settings["hold"]):
        raise LabError("--set: the thrust stand needs cmd_step > 0, cmd_stop > cmd_start and 0 < dt <= hold")
    if settings["noise_thrust"] < 0 or settings["scale_resolution"] < 0:
        raise LabError("--set noise_thrust/scale_resolution: expected values >= 0")
    return settings, (coef["thrust_a"], coef["thrust_b"], coef["thrust_d"])


class _ExcitedLQR:
    """Mixin: the LQR's command plus a PRBS (class attributes set per run)."""

    excitation: np.ndarray = np.zeros((1, 2))
    samples_per_bit: int = 1
    sample_time: float = 0.05

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        """The controller's command with this sample's PRBS value added."""
        u = super().step(t, y)  # type: ignore[misc]
        k = int(round(t / self.sample_time)) // self.samples_per_bit
        return u + self.excitation[min(k, len(self.excitation) - 1)]


def run_excitation(values: Mapping[str, Any] | None = None, seed: int = 0,
                   base: Params | None = None) -> tuple[Dataset, dict]:
    """The excitation experiment, run in closed loop by :func:`uavrig.sim.run` (the loop every run uses)."""
    from uavrig.controllers.lqr import LQRController
    from uavrig.scenario.schema import Scenario
    from uavrig.sim import run

    s, sensors, p = split_settings("excitation", values or {}, base)
    if not (s["ref_period"] > 0 and s["prbs_period"] >= s["dt"] and s["ref_amp"] >= 0 and s["thrust_amp"] >= 0
            and s["torque_amp"] >= 0):
        raise LabError("--set: excitation needs ref_period > 0, prbs_period >= dt and amplitudes >= 0")
    if abs(round(s["dt"] / DEFAULT_TIMESTEP) * DEFAULT_TIMESTEP - s["dt"]) > 1e-12:
        raise LabError(f"--set dt: {s['dt']} s is not a whole number of physics steps of {DEFAULT_TIMESTEP} s")
    rng = np.random.default_rng([seed, 1])  # the excitation's own stream; the sensor noise uses the run's seed
    n_ref = int(s["duration"] // s["ref_period"])
    steps = [(float(i * s["ref_period"]), *(rng.choice([-1.0, 1.0], 2) * s["ref_amp"]).tolist())
             for i in range(1, max(n_ref, 1) + 1) if i * s["ref_period"] < s["duration"]]
    n_bits = int(math.ceil(s["duration"] / s["prbs_period"])) + 1
    exc = rng.choice([-1.0, 1.0], (n_bits, 2)) * np.array([s["thrust_amp"], s["torque_amp"]])
    cls = type("ExcitedLQR", (_ExcitedLQR, LQRController),
               {"name": "lqr+prbs", "excitation": exc, "sample_time": s["dt"],
                "samples_per_bit": max(1, int(round(s["prbs_period"] / s["dt"])))})
    sc = Scenario({
        "name": "excitation", "duration": s["duration"], "Ts": s["dt"], "seed": int(seed), "params": p.changes(),
        "reference": {"steps": [{"t": t, "x": x, "y": y} for t, x, y in steps] or [{"t": 0.0, "x": 0.0, "y": 0.0}]},
        "sensors": {"noise_std": {n: float(sensors[f"noise_{n}"]) for n in OUTPUT_NAMES},
                    "quantization": bool(sensors["quantization"])},
    }, source="the excitation experiment")
    res = run(sc, cls)
    if res.meta.get("end_reason") != "completed":
        raise LabError(f"the excitation run did not complete ({res.meta.get('end_reason')}: "
                       f"{res.meta.get('message', '')}); lower ref_amp, thrust_amp or torque_amp")
    # The measurements: the sensor model applied to the true state logged at each sample. (The loop's own
    # measurement reads MuJoCo's sensors, which mj_step evaluates before it integrates: one physics step
    # old. The controller does not mind; an output-error fit would see it as a 1 ms delay.)
    sens = sensor_model(sensors)
    mrng = np.random.default_rng([seed, 2])
    y = np.array([sens.measure(xk[:4], mrng) for xk in np.asarray(res.x, float)])
    cols = {n: y[:, i] for i, n in enumerate(OUTPUT_NAMES)}
    cols["T"], cols["M"] = res.u_applied[:, 0], res.u_applied[:, 1]
    truth = _truth(p)
    doc = {"name": "excitation", "description": EXCITATION_DESCRIPTION, "locked": {}, "settings": s,
           "sensors": {k: (bool(v) if k == "quantization" else v) for k, v in sensors.items()}, "truth": truth,
           "seed": int(seed)}
    return Dataset(t=np.asarray(res.t, float), columns=cols, name="excitation", meta=doc), doc


def run_thrust_stand(values: Mapping[str, Any] | None = None, seed: int = 0) -> tuple[Dataset, dict]:
    """The thrust-stand experiment: a static map with scale noise and the scale's resolution."""
    from uavrig.realism.actuators import QuadraticThrustMap, ThrustMapError

    settings, (a, b, d) = thrust_stand_settings(values or {})
    try:
        tmap = QuadraticThrustMap(a, b, d, unit="kgf")
    except ThrustMapError as exc:
        raise LabError(str(exc)) from exc
    steps = np.arange(settings["cmd_start"], settings["cmd_stop"] + 1e-9, settings["cmd_step"])
    per = max(1, int(round(settings["hold"] / settings["dt"])))
    cmd = np.repeat(steps, per)
    t = np.arange(len(cmd)) * settings["dt"]
    rng = np.random.default_rng(seed)
    thrust = tmap.thrust(cmd) + rng.standard_normal(len(cmd)) * settings["noise_thrust"]
    res = settings["scale_resolution"]
    if settings["quantization"] and res > 0:
        thrust = np.round(thrust / res) * res
    doc = {"name": "thrust-stand", "description": THRUST_STAND_DESCRIPTION, "locked": {}, "settings": settings,
           "truth": {"thrust_a": a, "thrust_b": b, "thrust_d": d, "unit": "kgf"}, "seed": int(seed)}
    ds = Dataset(t=t, columns={"command": cmd, "thrust_N": thrust}, name="thrust-stand", meta=doc)
    return ds, doc


def split_settings(name: str, values: Mapping[str, Any], base: Params | None = None
                   ) -> tuple[dict[str, float], dict[str, float], Params]:
    """Check ``--set`` values: (experiment settings, sensor settings, parameters of the rig).

    Raises:
        LabError: an unknown experiment or key, or a value that is not a finite number.

    """
    if name not in EXPERIMENTS and name != "excitation":
        raise LabError(f"unknown experiment '{name}' (built in: {', '.join(EXPERIMENTS)}, excitation, thrust-stand)")
    settings = dict(EXCITATION_SETTINGS if name == "excitation" else EXPERIMENTS[name].settings)
    sensors: dict[str, float] = {f"noise_{k}": v for k, v in LAB_NOISE.items()} | {"quantization": 1.0}
    overrides: dict[str, float] = {}
    pnames = set(param_names()) - {"phi_damping"}
    for key, value in values.items():
        if key == "phi_damping":
            overrides[key] = value
            continue
        number = _set_number(key, value)
        if key in settings:
            settings[key] = number
        elif key in sensors:
            if number < 0:
                raise LabError(f"--set {key}: expected a value >= 0, got {value!r}")
            sensors[key] = number
        elif key in pnames:
            overrides[key] = number
        else:
            known = ", ".join([*settings, *SENSOR_SETTINGS])
            raise LabError(f"--set {key}: not a setting of '{name}' ({known}) nor a rig parameter")
    if not settings["duration"] > 0 or not 0 < settings["dt"] <= settings["duration"]:
        raise LabError(f"--set duration/dt: expected 0 < dt <= duration, got dt={settings['dt']}, "
                       f"duration={settings['duration']}")
    if settings["duration"] / settings["dt"] > 1e6:
        raise LabError("--set duration/dt: more than a million samples")
    try:
        params = (base or Params()).with_overrides(overrides, source="--set")
    except ValueError as exc:
        raise LabError(str(exc)) from exc
    return settings, sensors, params


def locked_spec(p: Params, locked: Mapping[str, float]) -> mujoco.MjSpec:
    """The rig's spec with the locked joints removed, their bodies welded at the held values.

    The pendulum's absolute-angle tendon is rebuilt over the joints that are left (its damping is the
    same rate then, the locked joint's rate being zero); the position sensors are dropped (the state is
    read from qpos).
    """
    spec = build_spec(p, scene=False)
    held = dict(locked)
    theta0 = held.get("theta", 0.0)
    if "x" in held:
        spec.body("guide").pos = [held["x"], 0.0, 0.0]
    if "y" in held:
        spec.body("trolley").pos = [0.0, 0.0, held["y"]]
    if "theta" in held:
        spec.body("quadrotor").quat = _quat_about_minus_y(theta0)
    if "phi" in held:
        # the pendulum's own hinge is relative to the quadrotor: welded at phi - theta; with theta free
        # the pendulum would turn with the quadrotor, so phi is held absolute only when theta is too
        if "theta" not in held:
            raise LabError("phi can be locked only together with theta (its hinge is on the quadrotor)")
        pend = spec.body("pendulum")
        pend.quat = _quat_about_minus_y(held["phi"] - theta0)
    tendon = spec.tendon("phi_absolute")
    t_damp = list(tendon.damping)
    spec.delete(tendon)
    for s in list(spec.sensors):
        spec.delete(s)
    for name in held:
        spec.delete(spec.joint(name))
    remaining = [n for n in ("theta", "phi") if n not in held]
    if remaining and t_damp[0] != 0.0:
        td = spec.add_tendon(name="phi_absolute")
        for n in remaining:
            td.wrap_joint(n, 1.0)
        td.damping = t_damp
    return spec


def _quat_about_minus_y(angle: float) -> list[float]:
    return [math.cos(angle / 2), 0.0, -math.sin(angle / 2), 0.0]


@dataclass
class LabRun:
    """What one experiment produced: sample times, true and measured outputs, the applied input."""

    t: np.ndarray
    y_true: np.ndarray  # (K, 4)
    y: np.ndarray  # (K, 4) measured
    u: np.ndarray  # (K, 2) applied [T, M], held from each sample to the next
    motors: np.ndarray  # (K, 2) [T_l, T_r]
    locked: dict[str, float]


def run_locked(p: Params, locked: Mapping[str, float], x0: np.ndarray, u_of_t: Callable[[float], np.ndarray],
               duration: float, dt: float, sensors: SensorModel, rng: np.random.Generator,
               timestep: float = DEFAULT_TIMESTEP) -> LabRun:
    """Simulate the MuJoCo rig with joints locked; the input is sampled and held every ``dt``."""
    spec = locked_spec(p, locked)
    spec.option.timestep = timestep
    spec.option.integrator = INTEGRATORS["RK4"]
    m = spec.compile()
    d = mujoco.MjData(m)
    held = dict(locked)
    adr = {n: (int(m.joint(jn).qposadr[0]), int(m.joint(jn).dofadr[0]))
           for n, jn in (("x", "x"), ("y", "y"), ("theta", "theta"), ("phi", "phi")) if n not in held}
    x0 = np.asarray(x0, float)
    for n, (qa, va) in adr.items():
        i = OUTPUT_NAMES.index(n)
        rel = x0[3] - x0[2] if n == "phi" else x0[i]  # the pendulum hinge is relative to the quadrotor
        relv = x0[7] - x0[6] if n == "phi" else x0[4 + i]
        d.qpos[qa], d.qvel[va] = rel, relv
    mujoco.mj_forward(m, d)
    n_samples = int(round(duration / dt)) + 1
    sub = max(1, int(round(dt / timestep)))
    if abs(sub * timestep - dt) > 1e-9 * dt:
        raise LabError(f"--set dt: {dt} s is not a whole number of physics steps of {timestep} s")

    def read() -> np.ndarray:
        q = np.array([held.get(n, np.nan) for n in OUTPUT_NAMES])
        for n, (qa, _) in adr.items():
            q[OUTPUT_NAMES.index(n)] = d.qpos[qa]
        if "phi" in adr:
            q[3] = q[2] + d.qpos[adr["phi"][0]]
        return q

    t = np.arange(n_samples) * dt
    y_true = np.empty((n_samples, 4))
    y = np.empty((n_samples, 4))
    u_app = np.empty((n_samples, 2))
    motors = np.empty((n_samples, 2))
    for k in range(n_samples):
        y_true[k] = read()
        y[k] = sensors.measure(y_true[k], rng)
        clipped, applied, _ = coords.clip_motors(u_of_t(t[k]), p.a1, p.thrust_max)
        d.ctrl[:] = clipped
        u_app[k], motors[k] = applied, clipped
        if k < n_samples - 1:
            for _ in range(sub):
                mujoco.mj_step(m, d)
            if not np.all(np.isfinite(d.qpos)):
                raise LabError(f"the experiment diverged at t = {d.time:.3f} s")
    return LabRun(t, y_true, y, u_app, motors, held)


def sensor_model(sensors: Mapping[str, float]) -> SensorModel:
    """The rig's sensor model with the lab's noise settings and (unless switched off) the encoders' steps."""
    noise = tuple(float(sensors[f"noise_{n}"]) for n in OUTPUT_NAMES)
    res = tuple(ENCODER_RESOLUTIONS[n] if sensors["quantization"] else 0.0 for n in OUTPUT_NAMES)
    return SensorModel(noise, res)  # type: ignore[arg-type]


def run_experiment(name: str, values: Mapping[str, Any] | None = None, seed: int = 0,
                   base: Params | None = None) -> tuple[LabRun, dict]:
    """Run a built-in experiment on the rig ``base`` (Table 1 by default) with ``values`` (settings and
    parameters) changed; returns the run and its experiment description (for the YAML).
    """
    settings, sensors, p = split_settings(name, values or {}, base)
    exp = EXPERIMENTS[name]
    locked = exp.locked(settings)
    run = run_locked(p, locked, exp.start(settings, p), exp.input(settings, p), settings["duration"],
                     settings["dt"], sensor_model(sensors), np.random.default_rng(seed))
    truth = _truth(p)
    doc = {
        "name": name,
        "description": exp.description,
        "locked": {k: float(v) for k, v in locked.items()},
        "settings": settings,
        "sensors": {k: (bool(v) if k == "quantization" else v) for k, v in sensors.items()},
        "truth": truth,
        "seed": int(seed),
    }
    return run, doc


def _truth(p: Params) -> dict[str, Any]:
    """The parameters of the lab's rig that differ from Table 1 (what a fit should find)."""
    table1 = Params().to_dict()
    return {k: v for k, v in p.to_dict().items() if v != table1[k]}


def to_dataset(run: LabRun, doc: Mapping[str, Any]) -> Dataset:
    """The run as the data format has it: the free outputs measured, the input as T, M."""
    cols = {n: run.y[:, i] for i, n in enumerate(OUTPUT_NAMES) if n not in run.locked}
    cols["T"], cols["M"] = run.u[:, 0], run.u[:, 1]
    return Dataset(t=run.t, columns=cols, locked=dict(run.locked), name=str(doc["name"]), meta=dict(doc))


def write_run(out_csv: str | Path, run: LabRun | Dataset, doc: Mapping[str, Any]) -> tuple[Path, Path]:
    """Write the CSV and, beside it with the same stem, the experiment YAML; returns both paths."""
    out_csv = Path(out_csv)
    ds = run if isinstance(run, Dataset) else to_dataset(run, doc)
    write_csv(out_csv, ds.t, ds.columns, comments=[f"uavrig experiment {doc['name']} (seed {doc['seed']})",
                                                   locked_note(ds.locked or doc.get("locked") or {})])
    yml = out_csv.with_suffix(".yaml")
    write_experiment(yml, {**doc, "data": [out_csv.name]})
    return out_csv, yml
