"""What a sweep's run builds before it flies: plant, linearization, controller design (scenario 3).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/sweep_setup.py

Three passes in one process; the first includes importing what a design needs (python-control).
"""

import time

from uavrig import sim
from uavrig.registry import load_controller_class, resolve_settings
from uavrig.scenario import load_scenario

sc = load_scenario("scenario3")
for _ in range(3):  # the first pass includes importing what the design needs
    t0 = time.perf_counter()
    sim.make_plant(sc)
    t1 = time.perf_counter()
    design = sim.make_design(sc)
    t2 = time.perf_counter()
    times = {}
    for name in ("pole-placement", "lqr"):
        cls = load_controller_class(name)
        _, settings = resolve_settings(cls, None, None)
        t3 = time.perf_counter()
        cls(design, settings).close()
        times[name] = time.perf_counter() - t3
    print(f"plant {1e3 * (t1 - t0):.1f} ms, linearization {1e3 * (t2 - t1):.1f} ms, "
          + ", ".join(f"{k} design {v:.3f} s" for k, v in times.items()))
