"""The loop's time grid, written once: the controller sample period and the physics step defaults,
and the names of the MuJoCo integrators a run may use.

Cheap to import (no MuJoCo): the scenario loader, the command line and the metrics read these
without loading the simulator; :mod:`uavrig.model.plant` maps the names to MuJoCo's integrator enum.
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
#: Relative tolerance within which two times name the same sample (times summed from Ts round apart).
SAME_TIME_RTOL = 1e-9


def same_time(a: float, b: float) -> bool:
    """True when the times ``a`` and ``b`` [s] name the same instant of the grid (:data:`SAME_TIME_RTOL`)."""
    return abs(a - b) <= SAME_TIME_RTOL * max(1.0, abs(b))
