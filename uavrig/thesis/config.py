"""The thesis's configuration: its design model, its loop, its scenarios (docs/thesis.md).

Built from the project's own pieces, not woven into them: the ``thesis-design`` parameters with the
Appendix A errata (:func:`uavrig.params.thesis_params`), the analytic plant (``plant: analytic``, RK4 at
1 ms, no end stops, an unlimited actuator) and the linear controllers' settings that give the thesis's
loop (:data:`THESIS_LOOP`). ``model="correct"`` is the same configuration on the correct model (Table 1,
no errata; the damping convention stays the thesis's absolute one, which is a convention, not an error).
"""

from __future__ import annotations

from typing import Any

from uavrig.params import Params, thesis_params
from uavrig.scenario.schema import Scenario

#: The models ``uavrig thesis --model`` offers.
MODELS: tuple[str, ...] = ("thesis", "correct")
#: The linear controllers' settings of the thesis's loop: u = -K [x_hat; x_I] (no hover feed-forward), the
#: predictor observer of eq. 34 started from zero, no anti-windup, and an actuator without limits.
THESIS_LOOP: dict[str, Any] = {
    "hover_feedforward": False,
    "observer_form": "predictor",
    "observer_init": "zero",
    "anti_windup": "none",
    "motor_limit": False,
}
#: The thesis's scenarios (sec. 2.9.3): reference steps [x, y] from rest at the origin.
SCENARIOS: dict[str, tuple[float, float]] = {"scenario1": (0.5, 0.0), "scenario2": (0.0, 0.5), "scenario3": (0.5, 0.5)}
#: Simulated time of each run [s] (every design has settled or diverged by then).
DURATION = 10.0
#: Travel of the analytic plant [m]: no end stops (the thesis's model has none).
NO_END_STOPS = 1000.0


def model_params(model: str) -> Params:
    """The parameters (errata included) of ``model``: ``"thesis"`` or ``"correct"``.

    Raises:
        ValueError: for another name.

    """
    if model == "thesis":
        p = thesis_params()
    elif model == "correct":
        p = Params(phi_damping="absolute")
    else:
        raise ValueError(f"unknown model '{model}' (expected one of {', '.join(MODELS)})")
    return p.replace(travel=NO_END_STOPS)


def scenario(name: str, model: str = "thesis", *, duration: float = DURATION) -> Scenario:
    """One of the thesis's scenarios on the analytic plant of ``model`` (no motor limit, no end stops)."""
    x, y = SCENARIOS[name]
    p = model_params(model)
    raw = {
        "name": f"{name}-{model}",
        "description": f"thesis {name} on the {model} model (analytic plant, unlimited actuator)",
        "duration": duration,
        "reference": {"steps": [{"t": 0.0, "x": x, "y": y}]},
        "plant": "analytic",
        "physics": {"integrator": "RK4", "timestep": 0.001, "motor_limit": False},
        "params": {**p.to_dict(), "errata": list(p.errata)},
    }
    return Scenario.from_dict(raw, source=f"thesis:{name}", name=f"{name}-{model}")
