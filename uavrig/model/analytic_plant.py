"""A plant that integrates the analytic model (:mod:`uavrig.model.equations`) instead of MuJoCo.

MuJoCo cannot represent the thesis's printed model (its gravity terms ``appA-Q3`` and ``appA-Q4``
are not the gravity of any body), so a run on that model integrates the Lagrangian equations
themselves. :class:`AnalyticPlant` is a :class:`~uavrig.model.plant.Plant` whose physics step is an
explicit step of the analytic model (``RK4`` or ``Euler`` at the scenario's physics step), compiled
once per chunk length as a CasADi Function; everything else (the mixer, motor clipping and its count,
snapshots, the state layout the rig logs) is the MuJoCo plant's, which keeps the state in a compiled
MJCF as a plain container (its joint limits are not used: the analytic model has no end stops).

With ``motor_limit=False`` the actuator is unlimited: the command [T, M] is applied as it is, of
either sign (the thesis's simulations had no motor limit).

Selected per scenario with ``plant: analytic`` (docs/scenarios.md); the cross-check against the
MuJoCo plant on the correct model is ``tests/model/test_analytic_plant.py``.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from uavrig import coords
from uavrig.model import equations
from uavrig.model.plant import DEFAULT_TIMESTEP, DivergenceError, Plant
from uavrig.params import Params
from uavrig.scenario.schema import ANALYTIC_INTEGRATORS, PLANTS  # noqa: F401 - the names, defined once there


@lru_cache(maxsize=32)
def _stepper(params: Params, dt: float, nsteps: int, integrator: str) -> ca.Function:
    """``F(x[8], u[2], f_load[2]) -> x[8]`` after ``nsteps`` explicit steps of ``dt`` with the inputs held."""
    f = equations.casadi_f_loaded(params)
    x = ca.SX.sym("x", coords.NX)
    u = ca.SX.sym("u", coords.NU)
    fl = ca.SX.sym("f_load", 2)
    xk = x
    for _ in range(nsteps):
        if integrator == "RK4":
            k1 = f(xk, u, fl)
            k2 = f(xk + dt / 2 * k1, u, fl)
            k3 = f(xk + dt / 2 * k2, u, fl)
            k4 = f(xk + dt * k3, u, fl)
            xk = xk + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        else:
            xk = xk + dt * f(xk, u, fl)
    return ca.Function("analytic_step", [x, u, fl], [xk])


class AnalyticPlant(Plant):
    """The rig as the analytic model, stepped like the MuJoCo :class:`~uavrig.model.plant.Plant`.

    Args:
        params: Rig parameters, errata included (``Params.errata``).
        timestep: Integration step [s].
        integrator: One of :data:`ANALYTIC_INTEGRATORS`.
        scene: Compile the container with the full scene.
        motor_limit: Clip each motor to 0..thrust_max (True, as the MuJoCo plant) or apply the command
            as it is (False: an unlimited actuator).

    """

    def __init__(
        self,
        params: Params | None = None,
        *,
        timestep: float = DEFAULT_TIMESTEP,
        integrator: str = "RK4",
        scene: bool = False,
        motor_limit: bool = True,
    ) -> None:
        if integrator not in ANALYTIC_INTEGRATORS:
            raise ValueError(f"unknown integrator '{integrator}' for the analytic plant; expected one of "
                             f"{list(ANALYTIC_INTEGRATORS)}")
        self.analytic_params = params or Params()
        self.integrator_name = integrator
        self.motor_limit = motor_limit
        self._force = np.zeros(2)
        self._mixer = coords.mixer_matrix(self.analytic_params.a1)
        # the container: the MJCF without the errata (it stores the state; its dynamics are not used)
        super().__init__(self.analytic_params.replace(errata=()), timestep=timestep, integrator="Euler", scene=scene)
        self.params = self.analytic_params

    def measure(self) -> np.ndarray:
        """Noise-free outputs y (4,) = [x, y, theta, phi] of the current state."""
        return self.state()[: coords.NY].copy()

    def apply(self, u: np.ndarray) -> np.ndarray:
        """Command u = [T, M] (2,): clipped through the motors as the MuJoCo plant does, or applied as it is."""
        if self.motor_limit:
            return super().apply(u)
        if not (np.isfinite(u[0]) and np.isfinite(u[1])):
            raise DivergenceError(f"non-finite input command u = {np.asarray(u).tolist()}")
        motors = coords.motors_from_input(np.asarray(u, dtype=float), self.params.a1)
        self.applied_motors = motors
        self.data.ctrl[:] = motors
        return np.asarray(u, dtype=float).copy()

    def set_load_force(self, force: np.ndarray | None) -> None:
        """Push the load: force [Fx, Fz] (2,) [N] (Fz up) at its centre of mass, held until changed."""
        self._force = np.zeros(2) if force is None else np.array([float(force[0]), float(force[1])])

    def reset(self, x0: np.ndarray | None = None) -> None:
        """Reset to state x0 (8,), motors at hover, counters zeroed, no load force."""
        self._force = np.zeros(2)
        super().reset(x0)

    def _advance(self, nsteps: int) -> None:
        F = _stepper(self.params, self.timestep, int(nsteps), self.integrator_name)
        u = self._mixer @ self.applied_motors
        x = np.asarray(F(self.state(), u, self._force)).reshape(coords.NX)
        qpos, qvel = coords.mujoco_from_state(x)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        self.data.time += nsteps * self.timestep

    def step_unchecked(self, nsteps: int = 1) -> None:
        """Advance ``nsteps`` integration steps with the input held (no checks)."""
        self._advance(nsteps)

    def step(self, nsteps: int = 1) -> None:
        """Advance ``nsteps`` integration steps.

        Raises:
            DivergenceError: when the state becomes non-finite.

        """
        self._advance(nsteps)
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise DivergenceError(f"simulation diverged at t = {self.data.time:.3f} s (non-finite state)")


def make_plant(params: Params, *, plant: str = "mujoco", timestep: float = DEFAULT_TIMESTEP,
               integrator: str = "RK4", scene: bool = False, motor_limit: bool = True) -> Plant:
    """The plant a scenario asks for: MuJoCo (``"mujoco"``) or the analytic model (``"analytic"``)."""
    if plant == "analytic":
        return AnalyticPlant(params, timestep=timestep, integrator=integrator, scene=scene, motor_limit=motor_limit)
    if plant != "mujoco":
        raise ValueError(f"unknown plant '{plant}'; expected one of {list(PLANTS)}")
    if params.errata:
        raise ValueError(f"the MuJoCo plant cannot represent the thesis's errata {list(params.errata)}; "
                         "use the analytic plant")
    if not motor_limit:
        raise ValueError("an unlimited actuator needs the analytic plant")
    return Plant(params, timestep=timestep, integrator=integrator, scene=scene)
