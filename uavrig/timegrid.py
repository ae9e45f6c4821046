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
