"""What a sweep's run builds before it flies: plant, linearization, controller design (scenario 3).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/sweep_setup.py

Three passes in one process; the first includes importing what a design needs (python-control).
The pole-placement design is timed twice per pass: with its placements computed (the per-process
cache of ``uavrig.controllers._linear_design`` emptied first: what a sweep's first sample, or a sample with
new rig parameters, pays) and again on a new linearization of the same rig (the placements reused).
"""

import time

from uavrig.controllers._linear_design import clear_place_cache

from uavrig import sim
from uavrig.registry import load_controller_class, resolve_settings
from uavrig.rig import make_plant
from uavrig.scenario.schema import load_scenario

sc = load_scenario("scenario3")
for _ in range(3):  # the first pass includes importing what the design needs
    clear_place_cache()
    t0 = time.perf_counter()
    make_plant(sc)
    t1 = time.perf_counter()
    design = sim.make_design(sc)
    t2 = time.perf_counter()
    times = {}
    for name, label in (("pole-placement", "pole-placement design"), ("pole-placement", "again (cached)"),
                        ("lqr", "lqr design")):
        cls = load_controller_class(name)
        _, settings = resolve_settings(cls, None, None)
        d = sim.make_design(sc) if "again" in label else design
        t3 = time.perf_counter()
        cls(d, settings).close()
        times[label] = time.perf_counter() - t3
    print(f"plant {1e3 * (t1 - t0):.1f} ms, linearization {1e3 * (t2 - t1):.1f} ms, "
          + ", ".join(f"{k} {v:.3f} s" for k, v in times.items()))
