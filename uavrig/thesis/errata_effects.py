"""The effect of each erratum: the thesis's configuration with one difference to the correct model undone at a time.

    python -m uavrig.thesis.errata_effects

prints, per variant, the pendulum mode, the phidd/phi entry of A_c and the scenario-3 peaks of LQR design2 and
pole set 1 in the thesis's loop (docs/thesis.md, "Each erratum and its effect").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavrig.params import Params, thesis_params
from uavrig.thesis.config import NO_END_STOPS, THESIS_LOOP

#: Variant name -> how its parameters differ from the thesis's design model.
VARIANTS: dict[str, dict[str, Any]] = {
    "thesis (printed model, m1 0.2, I_S1 0.098)": {},
    "Q[4] correct (g l m1)": {"errata": ("appA-G14", "appA-Q3")},
    "Q[3] correct (g (a2 m2 + a3 m1))": {"errata": ("appA-G14", "appA-Q4")},
    "G[1,4] correct": {"errata": ("appA-Q3", "appA-Q4")},
    "m1 = 0.3 (Table 1)": {"m1": 0.3},
    "I_S1 = 0.061 (Table 1)": {"I_S1": 0.061},
    "correct model (Table 1, no errata)": {"errata": (), "m1": 0.3, "I_S1": 0.061},
    "correct model, relative damping": {"errata": (), "m1": 0.3, "I_S1": 0.061, "phi_damping": "relative"},
}


def variant_params(changes: dict[str, Any]) -> Params:
    """The thesis's design parameters with ``changes`` (no end stops)."""
    return thesis_params().replace(travel=NO_END_STOPS, **changes)


def effects() -> list[dict[str, Any]]:
    """One dict per variant: pendulum mode [rad/s], A_c phidd/phi, and the scenario-3 peaks."""
    from uavrig import sim
    from uavrig.model.linearize import linearize
    from uavrig.scenario.schema import Scenario

    out = []
    for name, changes in VARIANTS.items():
        p = variant_params(changes)
        lin = linearize(p, source="analytic")
        omega = float(np.max(np.abs(np.linalg.eigvals(lin.A_c).imag)))
        row: dict[str, Any] = {"variant": name, "pendulum_rad_s": omega, "A_c[8,4]": float(lin.A_c[7, 3])}
        raw = {"duration": 10.0, "reference": {"steps": [{"t": 0.0, "x": 0.5, "y": 0.5}]}, "plant": "analytic",
               "physics": {"motor_limit": False}, "params": {**p.to_dict(), "errata": list(p.errata)}}
        sc = Scenario.from_dict(raw, source=name)
        for ctrl, preset in (("lqr", "design2"), ("pole-placement", "poles1")):
            r = sim.run(sc, ctrl, preset=preset, overrides=THESIS_LOOP)
            row[f"{preset} peak_T"] = float(r.metrics["peak_T"])
            row[f"{preset} peak_abs_M"] = float(r.metrics["peak_abs_M"])
        out.append(row)
    return out


if __name__ == "__main__":
    rows = effects()
    keys = list(rows[0])
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for r in rows:
        print("| " + " | ".join(r[k] if isinstance(r[k], str) else f"{r[k]:.3f}" for k in keys) + " |")
