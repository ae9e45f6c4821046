"""Small controllers used by the tests of the registry and the closed loop (not part of uavrig)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import control
import numpy as np

from uavrig.controller import Controller, DesignModel, Reference, StepInfo


class TruthLQR(Controller):
    """Full-state LQR on the true state (a study controller: it sets ``wants_true_state``).

    u = u_e - K (x - [r, 0, ...]); position does not enter the dynamics, so x = r, u = u_e is an
    equilibrium and the nominal steady-state error is zero.
    """

    name = "truth-lqr"
    description = "test controller: discrete LQR on the true state"
    presets: Mapping[str, Mapping[str, Any]] = {
        "soft": {"q_pos": 10.0, "r": 0.1},
        "firm": {"q_pos": 50.0, "r": 0.01},
    }
    default_preset = "soft"

    def __init__(self, design: DesignModel, settings: Mapping[str, Any]) -> None:
        super().__init__(design, settings)
        unknown = set(self.settings) - {"q_pos", "r", "extra"}
        if unknown:
            raise ValueError(f"unknown setting(s) {sorted(unknown)}")
        q = float(self.settings["q_pos"])
        Q = np.diag([q, q, 1.0, 1.0, 1.0, 1.0, 0.1, 0.1])
        R = float(self.settings["r"]) * np.eye(2)
        lin = design.linear
        self.K, _, _ = control.dlqr(lin.A_d, lin.B_d, Q, R)
        self.wants_true_state = True
        self.x_true = np.zeros(8)
        self.reference: Reference | None = None
        self.steps = 0

    def observe_true_state(self, x: np.ndarray) -> None:
        self.x_true = np.array(x, dtype=float)

    def reset(self, reference: Reference) -> None:
        self.reference = reference
        self.steps = 0

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        assert self.reference is not None
        r = self.reference(t)
        e = self.x_true.copy()
        e[:2] -= r
        u = self.design.u_e - self.K @ e
        self.steps += 1
        self._info = StepInfo(x_hat=self.x_true.copy(), values={"iterations": float(self.steps % 3)})
        return u


class Broken(Controller):
    """Returns NaN from the third step on (to test divergence handling)."""

    name = "broken"

    def reset(self, reference: Reference) -> None:
        self.k = 0

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        self.k += 1
        return self.design.u_e if self.k < 3 else np.array([np.nan, 0.0])


class FullThrust(Controller):
    """Asks both motors for far more than they can give: the rig runs into the top of its travel."""

    name = "full-thrust"

    def reset(self, reference: Reference) -> None:
        pass

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        return np.array([100.0, 0.0])


DOCS_PLUGINS = Path(__file__).resolve().parent.parent / "docs" / "plugins.md"


def plugin_example(folder: Path) -> Path:
    """Write the complete example controller of docs/plugins.md, verbatim, to folder/my_controller.py."""
    text = DOCS_PLUGINS.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    examples = [b for b in blocks if "class PDHover(Controller)" in b]
    assert len(examples) == 1, "docs/plugins.md must hold exactly one complete PDHover example"
    path = folder / "my_controller.py"
    path.write_text(examples[0])
    return path


class RaisesMidRun(Controller):
    """Holds hover thrust, then raises in its fifth step (a plugin bug in the middle of a run)."""

    name = "raises-mid-run"

    def reset(self, reference: Reference) -> None:
        self.k = 0

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        self.k += 1
        if self.k == 5:
            raise ZeroDivisionError("a plugin bug")
        return self.design.u_e
