"""uavrig: a planar quadrotor with a suspended load on a laboratory rig.

MuJoCo plant, analytic Lagrangian model, linearization and analysis, controller plugins,
scenarios, closed-loop simulation, metrics, plots and offscreen video.
"""

from uavrig.params import Params, ParamsError

__all__ = ["Params", "ParamsError", "__version__"]
__version__ = "0.1.0"
