"""The tables of docs/lab.md: controllers on the lab scenarios, and a sweep of the lab's conditions.

    python tools/lab_table.py controllers [--scenario lab] [--json out/lab.json]
    python tools/lab_table.py sweep [--ctrl lqr --preset design2 --set anti_windup=none]
    python tools/lab_table.py figures [--out docs/img]

``controllers`` runs each configuration of :data:`CONFIGS` on the scenario and prints a markdown table
(travel margin, travel-limit steps, safety trips, settling times, peaks). ``figures`` overlays the
thesis's LQR (no anti-windup), LQR design2 and the survivors design1 and design3 on ``lab``
(``lab_states.png``; ``lab_inputs.png`` without the first). ``sweep`` runs one configuration over a grid of the lab's
conditions (the motors' map and lag, the delays, the trolley's mass and friction), each varied from
the ideal rig towards the lab while the others stay ideal or at the lab's values, and prints where it
leaves the travel or diverges (without the supervisor, which would stop it first).
Runs are independent; NMPC configurations compile their solver once per parameter set (about a minute).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from uavrig import sim  # noqa: E402
from uavrig.scenario.schema import Scenario, load_scenario  # noqa: E402

#: (label, controller, preset, settings overrides)
CONFIGS: list[tuple[str, str, str, dict[str, Any]]] = [
    ("LQR design2, no anti-windup (the thesis's)", "lqr", "design2", {"anti_windup": "none"}),
    ("LQR design2", "lqr", "design2", {}),
    ("LQR design1", "lqr", "design1", {}),
    ("LQR design3", "lqr", "design3", {}),
    ("pole placement poles1, no anti-windup (the thesis's)", "pole-placement", "poles1", {"anti_windup": "none"}),
    ("pole placement poles1", "pole-placement", "poles1", {}),
    ("pole placement poles2", "pole-placement", "poles2", {}),
    ("NMPC n30 (the thesis's box, T up to 35 N)", "nmpc", "n30", {}),
    ("NMPC n30, motor polytope", "nmpc", "n30", {"input_set": "motors"}),
    ("pole placement robust (designed for the lab's latency, docs/robust.md)", "pole-placement", "robust", {}),
    ("LQR robust (designed for the lab's latency, docs/robust.md)", "lqr", "robust", {}),
]


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def row(m: dict[str, Any]) -> dict[str, Any]:
    """The columns of the tables from a run's metrics."""
    st = m["settling_time"]
    ok = (not m["diverged"] and m["min_travel_margin"] is not None and m["min_travel_margin"] > 0
          and m["safety_trips"] == 0 and all(m["settled"].values()))
    return {
        "end": "diverged" if m["diverged"] else m["end_reason"],
        "min_travel_margin": m["min_travel_margin"],
        "travel_limit_steps": m["travel_limit_steps"],
        "safety_trips": m["safety_trips"],
        "settle_x": st["x"], "settle_y": st["y"],
        "peak_T": m["peak_T"], "peak_abs_M": m["peak_abs_M"],
        "max_abs_theta": m["max_abs_theta"], "max_abs_phi": m["max_abs_phi"],
        "saturated_fraction": m["saturated_fraction"],
        "survived": ok,
    }


def controllers(scenario: str, json_path: str | None) -> None:
    """The controller table on one scenario."""
    sc = load_scenario(scenario)
    print(f"| configuration ({sc.name}) | end | min travel margin [m] | limit steps | safety trips | "
          "settle x [s] | settle y [s] | peak T [N] | peak abs M [N m] | max abs theta [rad] | "
          "max abs phi [rad] | saturated | survived |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    out = []
    for label, ctrl, preset, over in CONFIGS:
        r = row(sim.run(sc, ctrl, preset=preset, overrides=over or None).metrics)
        out.append({"configuration": label, "controller": ctrl, "preset": preset, "settings": over, **r})
        print(f"| {label} | {r['end']} | {_fmt(r['min_travel_margin'])} | {r['travel_limit_steps']} | "
              f"{r['safety_trips']} | {_fmt(r['settle_x'], 2)} | {_fmt(r['settle_y'], 2)} | {_fmt(r['peak_T'], 1)} | "
              f"{_fmt(r['peak_abs_M'], 2)} | {_fmt(r['max_abs_theta'], 2)} | {_fmt(r['max_abs_phi'], 2)} | "
              f"{_fmt(r['saturated_fraction'], 2)} | {_fmt(r['survived'])} |", flush=True)
    if json_path:
        with open(json_path, "w") as f:
            json.dump(out, f, indent=1)


#: The lab's conditions, one at a time: (label, changes to the lab scenario's raw mapping).
def _sweep_cases(lab: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    ideal_params = {"params": {}}
    ideal = {"actuators": None, "timing": None, "params": {}, "sensors": {"quantization": "encoders"}}
    return [
        ("the thesis's simulation (no motor limit: thrust_max 100 N)", {**ideal, "params": {"thrust_max": 100.0}}),
        ("ideal rig (Table 1, motors 17.65 N each, no lag, no delay)", ideal),
        ("+ eq. 18 map and limit only", {**ideal, "actuators": {"thrust_map": "eq18", "quantization_us": 1},
                                          "params": {"thrust_max": lab["params"]["thrust_max"]}}),
        ("+ motor lag 40 ms only", {**ideal, "actuators": {"motor_tau": 0.04}}),
        ("+ delays 10 + 10 ms only", {**ideal, "timing": dict(lab["timing"])}),
        ("+ m3 1.2 kg, c_y 1.0 only", {**ideal, "params": {"m3": 1.2, "c_y": 1.0}}),
        ("lab without the heavier trolley and friction", {**ideal_params,
                                                          "params": {"thrust_max": lab["params"]["thrust_max"]}}),
        ("lab with motor lag 20 ms", {"actuators": {**lab["actuators"], "motor_tau": 0.02}}),
        ("lab with motor lag 60 ms", {"actuators": {**lab["actuators"], "motor_tau": 0.06}}),
        ("lab with delays 20 + 20 ms", {"timing": {"command_delay": 0.02, "measurement_delay": 0.02}}),
        ("lab with m3 1.4 kg", {"params": {**lab["params"], "m3": 1.4}}),
        ("lab with c_y 2.0", {"params": {**lab["params"], "c_y": 2.0}}),
        ("lab", {}),
    ]


def sweep(scenario: str, ctrl: str, preset: str, over: dict[str, Any]) -> None:
    """One configuration over the lab's conditions."""
    base = dict(load_scenario(scenario).raw)
    base.pop("safety", None)  # no supervisor: where does the design itself leave the travel or diverge?
    label = " ".join([ctrl, preset, *(f"{k}={v}" for k, v in over.items())])
    print(f"| condition ({label}) | end | min travel margin [m] | limit steps | safety trips "
          "| settle x [s] | settle y [s] | max abs theta [rad] | saturated |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, change in _sweep_cases(base):
        raw = dict(base)
        for k, v in change.items():
            if v is None:
                raw.pop(k, None)
            else:
                raw[k] = v
        sc = Scenario.from_dict(raw, source=f"{scenario} ({label})", name=base.get("name", scenario))
        r = row(sim.run(sc, ctrl, preset=preset, overrides=over or None).metrics)
        print(f"| {label} | {r['end']} | {_fmt(r['min_travel_margin'])} | {r['travel_limit_steps']} | "
              f"{r['safety_trips']} | {_fmt(r['settle_x'], 2)} | {_fmt(r['settle_y'], 2)} | "
              f"{_fmt(r['max_abs_theta'], 2)} | {_fmt(r['saturated_fraction'], 2)} |", flush=True)


FIGURE_CONFIGS = [("design2, no anti-windup", "lqr", "design2", {"anti_windup": "none"}),
                  ("design2", "lqr", "design2", {}), ("design1", "lqr", "design1", {}),
                  ("design3", "lqr", "design3", {})]


def figures(scenario: str, out: str) -> None:
    """The states and inputs figures of docs/lab.md."""
    from pathlib import Path

    from uavrig.results.plots import plot_inputs, plot_states

    runs = []
    for label, ctrl, preset, over in FIGURE_CONFIGS:
        r = sim.run(scenario, ctrl, preset=preset, overrides=over or None)
        trips = r.metrics["safety_trips"]
        tripped = f", supervisor tripped at {r.meta['realism']['trips'][0]['t']:g} s" if trips else ""
        r.meta["preset"] = label + tripped  # the figure's legend
        runs.append(r)
    Path(out).mkdir(parents=True, exist_ok=True)
    print(plot_states(runs, Path(out) / "lab_states.png", title=f"States on {scenario}: LQR presets"))
    # without the wound-up command of the first (thousands of N), which would hide the others' inputs
    print(plot_inputs(runs[1:], Path(out) / "lab_inputs.png", title=f"Inputs on {scenario}: LQR presets with "
                                                                      "anti-windup"))


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("controllers", "sweep", "figures"))
    ap.add_argument("--out", default="docs/img", help="folder of the figures")
    ap.add_argument("--scenario", default="lab")
    ap.add_argument("--json", default=None, help="also write the controller table as JSON here")
    ap.add_argument("--ctrl", default="lqr")
    ap.add_argument("--preset", default="design2")
    ap.add_argument("--set", action="append", default=[], metavar="K=V", help="controller setting (sweep)")
    a = ap.parse_args(argv)
    if a.what == "controllers":
        controllers(a.scenario, a.json)
    elif a.what == "figures":
        figures(a.scenario, a.out)
    else:
        over: dict[str, Any] = {}
        for kv in a.set:
            k, _, v = kv.partition("=")
            over[k] = v
        sweep(a.scenario, a.ctrl, a.preset, over)
    return 0


if __name__ == "__main__":
    sys.exit(main())
