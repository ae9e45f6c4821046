"""The loop's time grid, written once: the controller sample period and the physics step defaults,
and the names of the MuJoCo integrators a run may use.

Cheap to import (no MuJoCo): the scenario loader, the command line and the metrics read these
without loading the simulator; :mod:`uavrig.plant` maps the names to MuJoCo's integrator enum.
"""

from __future__ import annotations

#: Controller sample period [s] (the thesis's; the linear presets' poles are given for it).
TS_DEFAULT = 0.05
#: MuJoCo step [s]; the sample period must be a whole multiple of it.
PHYSICS_TIMESTEP_DEFAULT = 0.001
#: MuJoCo integrators a run may use (names as in MuJoCo's ``mjtIntegrator``, without ``mjINT_``).
INTEGRATORS: tuple[str, ...] = ("Euler", "RK4", "implicit", "implicitfast")
#: The integrator of every run that names none.
INTEGRATOR_DEFAULT = "RK4"


#: RK4's stability limit on the negative real axis: a decay dx/dt = -x / tau stays stable for a step
#: h <= 2.785 tau (the root of 1 - z + z^2/2 - z^3/6 + z^4/24 = 1 in magnitude, z = h / tau).
RK4_DECAY_LIMIT = 2.785


def motor_lag_problem(motor_tau: float, timestep: float, integrator: str) -> str:
    """Why a motor lag cannot be simulated at this physics step ('' when it can).

    With RK4 the lag is an activation integrated with the state, unstable for a time constant below
    timestep / 2.785 (0.36 ms at the 1 ms step: the run ends at once with MuJoCo's bad-acceleration
    warning); the other integrators step it exactly, so any lag works there.
    """
    if integrator != "RK4" or not motor_tau > 0 or not timestep > 0:
        return ""
    shortest = timestep / RK4_DECAY_LIMIT
    if motor_tau >= shortest:
        return ""
    return (f"expected 0 (no lag) or at least {shortest * 1e3:.3g} ms for a motor lag, got {motor_tau * 1e3:.3g} ms: "
            f"RK4 at the {timestep * 1e3:g} ms physics step cannot integrate a faster one (use 0, a longer lag, "
            f"or physics.integrator: implicitfast)")
