"""The rig as it really is: the closed loop's plant side with real motors, sensors, delays and a supervisor.

:class:`RealRig` is a :class:`uavrig.rig.Rig` that fills the rig's two seams with the models of
:mod:`uavrig.realism.actuators`, :mod:`uavrig.realism.measurement` and :mod:`uavrig.realism.supervisor`, configured by a
:class:`Realism` (the scenario's ``actuators:``, ``timing:``, ``safety:`` sections and the extended
``sensors:`` keys, see ``docs/scenarios.md``). :func:`make_rig` builds a plain :class:`Rig` when
every realism setting is at its default, so such runs are the very same computation as before.

Where the command becomes the applied input (:meth:`RealRig.input_plan`), at sample k:

    controller command u_k -> supervisor (its safe action once tripped) -> mixer -> per motor: the ESC
    command by the believed map's inverse, rate limit, dead band, pulse quantization, the plant's map
    -> static thrusts -> transport delay d (applied d seconds after the sample, a queue across
    samples) -> the plant, where a motor lag (MuJoCo actuator dynamics) turns them into thrust.

Where the true output becomes the measurement (:meth:`RealRig.output_to_measurement`), at sample k:

    true state -> measurement delay -> encoders (offset, scale error, absolute angle encoders)
    -> the scenario's noise and quantization (the run's generator) -> dropout (its own generator).
"""

from __future__ import annotations

import collections
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from uavrig import coords
from uavrig.model.plant import Plant
from uavrig.realism.actuators import EscChain, LinearThrustMap
from uavrig.realism.measurement import DelayLine, Dropout, Encoders
from uavrig.realism.settings import DEFAULT_REALISM, Realism
from uavrig.realism.supervisor import Supervisor
from uavrig.results.run import RunResult
from uavrig.rig import Rig, scenario_plant
from uavrig.scenario.schema import Scenario, load_scenario


def realism_of(scenario: Scenario) -> Realism:
    """The scenario's realism settings (the defaults when it has none)."""
    return getattr(scenario, "realism", None) or DEFAULT_REALISM


class CommandDelay:
    """A transport delay of ``steps`` physics steps between a sample and the input change it causes."""

    def __init__(self, steps: int, substeps: int) -> None:
        self.steps, self.substeps = int(steps), int(substeps)
        self.reset(np.zeros(2))

    def reset(self, u0: np.ndarray) -> None:
        """A new run: ``u0`` (2,) is in force, nothing in flight."""
        self.current = np.asarray(u0, dtype=float).copy()
        self._queue: collections.deque[tuple[int, np.ndarray]] = collections.deque()

    def plan(self, k: int, u: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """The input changes within sample k (offsets in physics steps, first at 0) after sending ``u`` at it."""
        start = k * self.substeps
        end = start + self.substeps
        self._queue.append((start + self.steps, np.asarray(u, dtype=float).copy()))
        plan: list[tuple[int, np.ndarray]] = [(0, self.current)]
        while self._queue and self._queue[0][0] < end:
            n, uu = self._queue.popleft()
            off = n - start
            if off <= 0:
                plan[0] = (0, uu)
            else:
                plan.append((off, uu))
            self.current = uu
        return plan


class RealRig(Rig):
    """A :class:`Rig` with the real rig's motors, sensors, delays and supervisor (see the module docstring).

    Args:
        scenario: A resolved Scenario, or a built-in scenario name or YAML path.
        realism: The settings; by default the scenario's.
        plant: A plant to use; by default one is built with the motor lag of ``realism``.

    """

    def __init__(self, scenario: Scenario | str, realism: Realism | None = None, plant: Plant | None = None) -> None:
        sc = load_scenario(scenario)
        self.realism = rz = realism if realism is not None else realism_of(sc)
        p = sc.params
        if plant is None:
            plant = make_plant(sc) if sc.plant != "mujoco" else Plant(
                p, timestep=sc.physics_timestep, integrator=sc.integrator, scene=False, motor_tau=rz.motor_tau)
        dt = plant.timestep
        self._cmd_steps = int(round(rz.command_delay / dt))
        self.chain: EscChain | None = None
        if rz.uses_esc_chain:
            thrust_map = rz.make_thrust_map() or LinearThrustMap(p.thrust_max, esc=rz.esc_command)
            self.chain = EscChain(thrust_map, rz.esc, sc.Ts)
        self.cmd_delay = CommandDelay(self._cmd_steps, sc.substeps) if self._cmd_steps else None
        self.meas_delay = DelayLine(rz.measurement_delay, sc.Ts) if rz.measurement_delay > 0 else None
        self.encoders = Encoders(rz.encoders) if rz.encoders.active else None
        self.dropout = Dropout(rz.dropout, sc.seed, rz.dropout_outputs) if rz.dropout > 0 else None
        self.supervisor = Supervisor(rz.safety, travel=p.travel, hover_thrust=p.hover_thrust, Ts=sc.Ts, a1=p.a1,
                                     thrust_max=p.thrust_max) if rz.safety.enabled else None
        super().__init__(sc, plant)

    def reset(self) -> np.ndarray:
        """Start the run again (the models' states too); returns y_0 (4,)."""
        p = self.scenario.params
        hover_motors = coords.motors_from_input(np.array(p.u_hover), p.a1)
        if self.chain is not None:
            self.chain.reset(hover_motors)
        if self.cmd_delay is not None:
            self.cmd_delay.reset(np.array(p.u_hover, dtype=float))
        for part in (self.meas_delay, self.encoders, self.dropout, self.supervisor):
            if part is not None:
                part.reset()
        return super().reset()

    @property
    def command_delay_s(self) -> float:
        """The transport delay as applied [s] (a whole number of physics steps)."""
        return self._cmd_steps * self.dt

    def input_plan(self, u_cmd: np.ndarray) -> Sequence[tuple[int, np.ndarray]]:
        """Supervisor, ESC chain and transport delay between the command and the plant (module docstring)."""
        u = np.asarray(u_cmd, dtype=float)
        if self.supervisor is not None:
            u = self.supervisor.filter(self.t, self.measurement, u)
        if self.chain is not None:
            a1 = self.scenario.params.a1
            clips = self.chain.clips
            static = self.chain.step(coords.motors_from_input(u, a1))
            if self.chain.clips > clips:  # a demand outside the map's range: the motors saturate
                self.plant.events.motor_clips += 1
            u = coords.input_from_motors(static, a1)
        if self.cmd_delay is not None:
            return self.cmd_delay.plan(self.k, u)
        return [(0, u)]

    def output_to_measurement(self, y_true: np.ndarray) -> np.ndarray:
        """Delay, encoders, the scenario's noise and quantization, dropout (module docstring)."""
        y = y_true
        if self.meas_delay is not None:
            y = self.meas_delay.push(y_true, self.plant.state()[coords.NY:])  # rates for the interpolation
        if self.encoders is not None:
            y = self.encoders.read(y)
        y = self.scenario.sensors.measure(y, self.rng)
        if self.dropout is not None:
            y = self.dropout.apply(y)
        return y

    def realism_meta(self) -> dict[str, Any]:
        """What the realism models did in this run (the run's ``meta["realism"]``)."""
        rz, sup = self.realism, self.supervisor
        return {
            "thrust_map": rz.thrust_map,
            "motor_tau": rz.motor_tau,
            "command_delay_s": self.command_delay_s,
            "measurement_delay_s": rz.measurement_delay,
            "sensor_dropouts": 0 if self.dropout is None else self.dropout.count,
            "esc_clips": 0 if self.chain is None else self.chain.clips,
            "supervisor": rz.safety.enabled,
            "safety_trips": 0 if sup is None else len(sup.trips),
            "trips": [] if sup is None else [{"t": tr.t, "reason": tr.reason} for tr in sup.trips],
        }

    def result(self, meta: Mapping[str, Any] | None = None) -> RunResult:
        """The run so far as a RunResult; ``meta["realism"]`` says what the realism models did."""
        return super().result({**(meta or {}), "realism": self.realism_meta()})


def make_plant(scenario: Scenario | str) -> Plant:
    """The scenario's plant, the MuJoCo one with its motor lag (rig only, no scene), or the analytic one."""
    sc = load_scenario(scenario)
    if sc.plant != "mujoco":
        return scenario_plant(sc)
    return Plant(sc.params, timestep=sc.physics_timestep, integrator=sc.integrator, scene=False,
                 motor_tau=realism_of(sc).motor_tau)


def make_rig(scenario: Scenario | str, plant: Plant | None = None) -> Rig:
    """The rig for a scenario: a plain :class:`Rig` when its realism settings are all default, else a RealRig."""
    sc = load_scenario(scenario)
    rz = realism_of(sc)
    if rz.is_default:
        return Rig(sc, plant)
    if plant is not None and (rz.motor_tau > 0) != bool(plant.model.na):
        raise ValueError("the plant's motor lag does not match the scenario's (build it with make_plant)")
    return RealRig(sc, rz, plant)


__all__ = ["CommandDelay", "RealRig", "make_plant", "make_rig", "realism_of"]
