"""The MuJoCo plant: the rig's MJCF edited from a :class:`~uavrig.params.Params` object, and a
thin stepping wrapper that speaks the thesis's state and input.

The plant knows nothing of controllers or scenarios. It takes an input u = [T, M], maps it through
the mixer to the two motors, clips each motor to 0..thrust_max (and counts it), steps MuJoCo at its
fine physics step, and reports travel-limit hits and MuJoCo warnings instead of absorbing them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from uavrig import coords
from uavrig import timegrid as sampling
from uavrig.errors import RunError
from uavrig.params import Params
from uavrig.resources import rig_path, scene_path

#: MuJoCo's integrator enum for each name of :data:`uavrig.timegrid.INTEGRATORS`.
INTEGRATORS: dict[str, int] = {
    name: int(getattr(mujoco.mjtIntegrator, f"mjINT_{name.upper()}")) for name in sampling.INTEGRATORS
}
DEFAULT_TIMESTEP = sampling.PHYSICS_TIMESTEP_DEFAULT
DEFAULT_INTEGRATOR = sampling.INTEGRATOR_DEFAULT

_WARNINGS: tuple[tuple[str, int], ...] = tuple(
    (k.removeprefix("mjWARN_"), int(v)) for k, v in mujoco.mjtWarning.__members__.items() if k.startswith("mjWARN_")
)
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_STATE = int(mujoco.mjtState.mjSTATE_INTEGRATION)  # everything mj_step reads: state, controls, forces, warm start
_PLACEHOLDER_INERTIA = 1e-3  # rotational inertia of the two sliding bodies: they never rotate


class DivergenceError(RunError, RuntimeError):
    """The simulation left the physically meaningful region (NaN, or MuJoCo flagged bad accelerations)."""


def _linear_damping(c: float) -> list[float]:
    return [c, 0.0, 0.0]


def build_spec(p: Params, *, scene: bool = True, path: Path | None = None) -> mujoco.MjSpec:
    """Load the rig's MJCF (the scene by default) and write every parameter of ``p`` into it.

    Args:
        p: Rig parameters; each physical value of the model comes from here.
        scene: Load ``scene.xml`` (rig + floor, lights, cameras, reference marker) instead of ``rig.xml``.
        path: An MJCF file to load instead of the built-in one (it must have the same named elements).

    Returns:
        The edited, not yet compiled, spec.

    """
    spec = mujoco.MjSpec.from_file(str(path or (scene_path() if scene else rig_path())))
    spec.option.gravity = [0.0, 0.0, -p.g]

    def body(name: str) -> mujoco.MjsBody:
        b = spec.body(name)
        if b is None:
            raise ValueError(f"MJCF model has no body '{name}'")
        return b

    def set_inertial(name: str, mass: float, pos: tuple[float, float, float], inertia: float) -> None:
        b = body(name)
        b.explicitinertial = True
        b.mass = mass
        b.ipos = list(pos)
        b.inertia = [inertia, inertia, inertia]
        b.iquat = [1.0, 0.0, 0.0, 0.0]

    set_inertial("guide", p.m4, (0.0, 0.0, 0.0), _PLACEHOLDER_INERTIA)
    set_inertial("trolley", p.m3, (0.0, 0.0, 0.0), _PLACEHOLDER_INERTIA)
    set_inertial("quadrotor", p.m2, (0.0, 0.0, -p.a2), p.I_S2)
    set_inertial("pendulum", p.m1, (0.0, 0.0, -p.l), p.I_S1)
    body("pendulum").pos = [0.0, 0.0, -p.a3]

    # MuJoCo 4 stores joint and tendon damping as a vector whose first entry is the linear coefficient.
    for name, damping in (("x", p.c_x), ("y", p.c_y), ("theta", p.c_theta)):
        spec.joint(name).damping = _linear_damping(damping)
    for name in ("x", "y"):
        spec.joint(name).range = [-p.travel, p.travel]
        spec.joint(name).limited = mujoco.mjtLimited.mjLIMITED_TRUE
    tendon = spec.tendon("phi_absolute")
    if p.phi_damping == "relative":
        spec.joint("phi").damping = _linear_damping(p.c_phi)
        tendon.damping = _linear_damping(0.0)
    else:
        spec.joint("phi").damping = _linear_damping(0.0)
        tendon.damping = _linear_damping(p.c_phi)

    # Geometry that follows the parameters (visual only: geoms carry no mass here).
    spec.site("thrust_left").pos = [-p.a1, 0.0, -p.a2]
    spec.site("thrust_right").pos = [p.a1, 0.0, -p.a2]
    spec.geom("prop_left").pos = [-p.a1, 0.0, -p.a2 + 0.03]
    spec.geom("prop_right").pos = [p.a1, 0.0, -p.a2 + 0.03]
    spec.geom("arms").pos = [0.0, 0.0, -p.a2]
    spec.geom("arms").size = [p.a1, 0.012, 0.01]
    spec.geom("hub").pos = [0.0, 0.0, -p.a2]
    spec.geom("hanger").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -max(p.a2, p.a3)]
    spec.geom("rope").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -p.l]
    spec.geom("load").pos = [0.0, 0.0, -p.l]
    spec.site("load").pos = [0.0, 0.0, -p.l]
    spec.geom("guide_bar").size = [0.015, 0.015, p.travel + 0.2]

    for name in ("motor_left", "motor_right"):
        act = spec.actuator(name)
        act.ctrlrange = [0.0, p.thrust_max]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


def build_model(
    p: Params,
    *,
    scene: bool = True,
    timestep: float = DEFAULT_TIMESTEP,
    integrator: str = DEFAULT_INTEGRATOR,
    eulerdamp: bool = True,
    motor_tau: float = 0.0,
) -> mujoco.MjModel:
    """Compile the rig for parameters ``p`` with the given physics step [s] and integrator.

    ``eulerdamp=False`` disables MuJoCo's implicit damping in the Euler integrator (used by the
    linearization, so that finite differences of one Euler step give the continuous Jacobians).
    ``motor_tau`` > 0 [s] gives each motor a first-order lag from its control to its thrust, as MuJoCo
    actuator dynamics integrated at the physics step (one activation per motor); 0 = thrust follows
    the control at once (no activation state).
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator '{integrator}'; expected one of {sorted(INTEGRATORS)}")
    if not timestep > 0:
        raise ValueError(f"physics timestep must be positive, got {timestep}")
    if not (math.isfinite(motor_tau) and motor_tau >= 0):
        raise ValueError(f"motor time constant must be >= 0, got {motor_tau}")
    spec = build_spec(p, scene=scene)
    spec.option.timestep = timestep
    spec.option.integrator = INTEGRATORS[integrator]
    if motor_tau > 0:
        # RK4 integrates the activation with the state ("filter"); the other integrators step it
        # exactly ("filterexact"); either way the step response is 1 - exp(-t / tau) to round-off / 5e-9
        dyn = mujoco.mjtDyn.mjDYN_FILTER if integrator == "RK4" else mujoco.mjtDyn.mjDYN_FILTEREXACT
        for name in ("motor_left", "motor_right"):
            act = spec.actuator(name)
            act.dyntype = dyn
            act.dynprm = [motor_tau] + [0.0] * (len(act.dynprm) - 1)
    if not eulerdamp:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    return spec.compile()


@dataclass
class PlantEvents:
    """What the plant reports instead of absorbing silently.

    Attributes:
        motor_clips: Number of input updates where a motor command was outside 0..thrust_max.
        limit_steps: Number of physics steps with a travel-limit (x or y) constraint active.
        limit_joints: Names of the joints whose travel limit was hit.
        first_limit_time: Simulation time [s] of the first limit hit, or None.
        warnings: MuJoCo warning counters that were non-zero, by warning name.

    """

    motor_clips: int = 0
    limit_steps: int = 0
    limit_joints: set[str] = field(default_factory=set)
    first_limit_time: float | None = None
    warnings: dict[str, int] = field(default_factory=dict)


class Plant:
    """The MuJoCo rig, stepped in the thesis's coordinates.

    Args:
        params: Rig parameters.
        timestep: MuJoCo physics step [s].
        integrator: One of :data:`INTEGRATORS`.
        scene: Compile the full scene (needed for rendering); the rig alone otherwise.
        motor_tau: Time constant of a first-order lag from each motor's control to its thrust [s]
            (0: none; see :func:`build_model`).

    """

    def __init__(
        self,
        params: Params | None = None,
        *,
        timestep: float = DEFAULT_TIMESTEP,
        integrator: str = DEFAULT_INTEGRATOR,
        scene: bool = True,
        motor_tau: float = 0.0,
    ) -> None:
        self.params = params or Params()
        self.model = build_model(self.params, scene=scene, timestep=timestep, integrator=integrator,
                                 motor_tau=motor_tau)
        self.data = mujoco.MjData(self.model)
        self.events = PlantEvents()
        #: The motor thrusts applied now (2,), after clipping; ``apply`` replaces the array, never edits it,
        #: so a reader may keep it without a copy (the rig's log does).
        self.applied_motors = np.zeros(2)
        self._limit_jnt = {self.model.joint(n).id: n for n in ("x", "y")}
        self._limit_qpos = np.array([self.model.jnt_qposadr[j] for j in self._limit_jnt])
        self._state_size = mujoco.mj_stateSize(self.model, _STATE)
        self._load_body = self.model.body("pendulum").id
        self.reset()

    @property
    def timestep(self) -> float:
        """Physics step [s]."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    def reset(self, x0: np.ndarray | None = None) -> None:
        """Reset to state x0 (8,) (rest at the origin by default), motors at hover, counters zeroed."""
        mujoco.mj_resetData(self.model, self.data)
        if x0 is not None:
            self.set_state(x0)
        self.events = PlantEvents()
        self.apply(np.array(self.params.u_hover))
        if self.model.na:  # lagging motors start at the thrust they are commanded (hover)
            self.data.act[:] = self.data.ctrl
        self.events.motor_clips = 0
        mujoco.mj_forward(self.model, self.data)

    def set_state(self, x: np.ndarray) -> None:
        """Set the thesis state x (8,) without stepping."""
        x = np.asarray(x, dtype=float)
        if x.shape != (coords.NX,):
            raise ValueError(f"state must have shape (8,), got {x.shape}")
        qpos, qvel = coords.mujoco_from_state(x)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> np.ndarray:
        """Thesis state x (8,) = [x, y, theta, phi, xd, yd, thetad, phid]."""
        return coords.state_from_mujoco(self.data.qpos, self.data.qvel)

    def measure(self) -> np.ndarray:
        """Noise-free outputs y (4,) = [x, y, theta, phi] read from the model's sensors."""
        return coords.outputs_from_sensors(self.data.sensordata)

    def apply(self, u: np.ndarray) -> np.ndarray:
        """Command u = [T, M] (2,): mix to the motors, clip each to 0..thrust_max, hold until changed.

        Returns:
            The input [T, M] (2,) that the clipped motors actually give.

        """
        if not (math.isfinite(u[0]) and math.isfinite(u[1])):
            raise DivergenceError(f"non-finite input command u = {np.asarray(u).tolist()}")
        clipped, applied, was_clipped = coords.clip_motors(u, self.params.a1, self.params.thrust_max)
        if was_clipped:
            self.events.motor_clips += 1
        self.applied_motors = clipped
        self.data.ctrl[:] = clipped
        return applied

    def set_load_force(self, force: np.ndarray | None) -> None:
        """Push the load: force [Fx, Fz] (2,) [N] (Fz up) at its centre of mass, held until changed.

        ``None`` removes it. Applied through MuJoCo's ``xfrc_applied`` on the pendulum body, whose
        centre of mass is the load; :meth:`reset` clears it.
        """
        f = np.zeros(6)
        if force is not None:
            f[0], f[2] = float(force[0]), float(force[1])
        self.data.xfrc_applied[self._load_body] = f

    @property
    def motors(self) -> np.ndarray:
        """Applied motor thrusts [T_l, T_r] (2,) [N] (the controls; a lagging motor is approaching them)."""
        return self.applied_motors.copy()

    @property
    def motor_thrusts(self) -> np.ndarray:
        """The thrusts the propellers give now [T_l, T_r] (2,) [N]: the lag's state, or the controls without one."""
        return self.data.act.copy() if self.model.na else self.applied_motors.copy()

    @property
    def limit_qpos(self) -> np.ndarray:
        """Addresses in ``data.qpos`` of the two joints with travel limits, x and y (2,)."""
        return self._limit_qpos.copy()

    def snapshot(self) -> np.ndarray:
        """The MuJoCo state that the next step depends on (``mjSTATE_INTEGRATION``), for :meth:`restore`."""
        buf = np.empty(self._state_size)
        mujoco.mj_getState(self.model, self.data, buf, _STATE)
        return buf

    def snapshot_into(self, buf: np.ndarray) -> None:
        """:meth:`snapshot` into a preallocated array (no allocation)."""
        mujoco.mj_getState(self.model, self.data, buf, _STATE)

    def restore(self, buf: np.ndarray, motors: np.ndarray, motor_clips: int) -> None:
        """Go back to a :meth:`snapshot`: the stepping from there repeats bit for bit.

        Args:
            buf: The snapshot.
            motors: The motor controls :attr:`motors` had then (2,).
            motor_clips: ``events.motor_clips`` then.

        """
        mujoco.mj_setState(self.model, self.data, buf, _STATE)
        self.applied_motors = np.array(motors, dtype=float)
        self.events.motor_clips = motor_clips

    def step_unchecked(self, nsteps: int = 1) -> None:
        """Advance ``nsteps`` physics steps in one ``mj_step(m, d, nstep)`` call, with no checks.

        Exactly the physics of :meth:`step`; the caller checks afterwards, and steps
        again with :meth:`step` from a :meth:`snapshot` when a travel limit may have been touched (the
        per-step limit count needs it).
        """
        mujoco.mj_step(self.model, self.data, nstep=nsteps)

    @property
    def bad_acceleration(self) -> bool:
        """True when MuJoCo's bad-acceleration warning counter is non-zero."""
        return bool(self.data.warning.number[_BADQACC])

    def step(self, nsteps: int = 1) -> None:
        """Advance ``nsteps`` physics steps, recording travel-limit hits and MuJoCo warnings.

        Raises:
            DivergenceError: when the state becomes non-finite or MuJoCo reports bad accelerations.

        """
        m, d = self.model, self.data
        for _ in range(nsteps):
            mujoco.mj_step(m, d)
            if d.nefc:
                self._record_limits()
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise DivergenceError(f"simulation diverged at t = {d.time:.3f} s (non-finite state)")
        self.collect_warnings()
        if self.events.warnings.get("BADQACC"):
            raise DivergenceError(f"MuJoCo reported bad accelerations at t = {d.time:.3f} s")

    def _record_limits(self) -> None:
        d = self.data
        hit = False
        for i in range(d.nefc):
            if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT:
                name = self._limit_jnt.get(int(d.efc_id[i]))
                if name is not None:
                    self.events.limit_joints.add(name)
                    hit = True
        if hit:
            self.events.limit_steps += 1
            if self.events.first_limit_time is None:
                self.events.first_limit_time = float(d.time)

    def collect_warnings(self) -> None:
        """Turn MuJoCo's warning counters into the plant's warning events (the rig calls it once per sample)."""
        numbers = self.data.warning.number  # MuJoCo's counters, one array read
        if numbers.any():
            for name, w in _WARNINGS:
                n = int(numbers[w])
                if n:
                    self.events.warnings[name] = n
