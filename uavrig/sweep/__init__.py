"""Monte Carlo and grid sweeps: many runs of one scenario with uncertain quantities, on all local
cores or a Ray cluster, with a table of rows, a report and figures. See ``docs/sweeps.md``.

A sweep stands on the closed loop: each sample is a fully resolved scenario run through
:func:`uavrig.sim.run`, so a row is the run ``uavrig sim`` makes of that scenario.
"""

from __future__ import annotations

from uavrig.sweep.report import make_report, summarize
from uavrig.sweep.run import Outcome, Plan, SweepInterruptedError, WorkerPool, plan, run_sweep
from uavrig.sweep.spec import Sweep, SweepError, builtin_sweeps, load_sweep

__all__ = ["Sweep", "SweepError", "SweepInterruptedError", "load_sweep", "builtin_sweeps", "plan", "Plan",
           "run_sweep", "Outcome", "WorkerPool", "make_report", "summarize"]
