"""The controller plugin interface.

A controller is built from its settings and the design model, reset with the run's reference, and
then called once per sample period Ts with the measured outputs y = [x, y, theta, phi] (never the
true state). It returns the input u = [T, M] and reports what it wants logged.

Lifecycle, as the closed loop (:mod:`uavrig.sim`) drives it::

    ctrl = ControllerClass(design, settings)      # settings: the preset merged with user overrides
    ctrl.reset(reference)                          # reference(t) -> [x_ref, y_ref]
    for k in range(n):
        u = ctrl.step(k * Ts, y_k)                 # u = [T, M], held for one period (ZOH)
        info = ctrl.info()                         # StepInfo of that step, logged by the loop

Controllers are found by name through the ``uavrig.controllers`` entry-point group (see
``docs/plugins.md``) or from a file as ``path/to/file.py:ClassName``.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from uavrig.linearize import LinearModel
from uavrig.params import Params


class Reference(Protocol):
    """A position reference over time: ``reference(t)`` gives [x_ref, y_ref] (2,) [m] at time t [s]."""

    def __call__(self, t: float) -> np.ndarray:
        """Reference position (2,) at time t."""
        ...


@dataclass(frozen=True, kw_only=True)
class DesignModel:
    """What a controller may know about the plant when it is designed.

    Attributes:
        params: The rig's parameters (the same object the plant was built from).
        linear: Linearization about hover and its ZOH discretization at ``Ts``
            (from the MuJoCo model unless the user asked otherwise).
        Ts: Sample period [s].

    """

    params: Params
    linear: LinearModel
    Ts: float

    @property
    def u_e(self) -> np.ndarray:
        """Hover input [T, M] (2,)."""
        return np.array(self.params.u_hover)


class Status(enum.Enum):
    """Outcome of one controller step."""

    OK = "ok"
    FALLBACK = "fallback"  # the controller could not compute a fresh input and applied a stated fallback
    FAILED = "failed"  # the controller could not produce any valid input


@dataclass
class StepInfo:
    """What a controller reports about its last step (logged by the closed loop each sample).

    Attributes:
        status: Outcome of the step.
        x_hat: State estimate (8,) used for the step, thesis order, or None.
        x_int: Integrator state (2,), or None.
        values: Further scalars to log (for example ``solve_time_ms``, ``iterations``, ``budget_overrun``).
        message: A short human-readable note when status is not OK.

    """

    status: Status = Status.OK
    x_hat: np.ndarray | None = None
    x_int: np.ndarray | None = None
    values: dict[str, float] = field(default_factory=dict)
    message: str = ""


class Controller(ABC):
    """Base class of all controllers.

    Subclasses set ``name``, ``presets`` (preset name -> settings mapping) and ``default_preset``,
    and implement :meth:`reset` and :meth:`step`. The constructor receives the design model and the
    settings of the chosen preset (already merged with any overrides); it should validate them and
    raise ``ValueError`` naming the bad key.
    """

    name: ClassVar[str] = ""
    presets: ClassVar[Mapping[str, Mapping[str, Any]]] = {}
    default_preset: ClassVar[str] = ""
    description: ClassVar[str] = ""

    def __init__(self, design: DesignModel, settings: Mapping[str, Any]) -> None:
        self.design = design
        self.settings = dict(settings)
        self._info = StepInfo()

    @abstractmethod
    def reset(self, reference: Reference) -> None:
        """Prepare a run that will track ``reference``; clear estimator and integrator states."""

    @abstractmethod
    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        """One sample: measured outputs y (4,) at time t [s] -> input u = [T, M] (2,)."""

    def info(self) -> StepInfo:
        """What the last :meth:`step` wants logged."""
        return self._info

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (solvers, files); called once after the run."""
