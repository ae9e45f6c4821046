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
``docs/plugins.md``) or from a file as ``path/to/file.py:ClassName``, and built in one place,
:func:`uavrig.registry.build_controller`, which also sets :attr:`Controller.preset`.

Every hook a controller may provide is declared on :class:`Controller` with its default; the
optional ones (:meth:`Controller.poles`, :meth:`Controller.export`) raise ``NotImplementedError``
unless a subclass overrides them, and :meth:`Controller.implements` says whether it did.

This module is cheap to import (no MuJoCo, python-control or CasADi): the command line reads a
controller class's presets and description through it.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from uavrig.coords import NU
from uavrig.params import Params

if TYPE_CHECKING:  # a type hint only: importing it would load MuJoCo and python-control
    from uavrig.model.linearize import LinearModel


class Reference(Protocol):
    """A position reference over time: ``reference(t)`` gives [x_ref, y_ref] (2,) [m] at time t [s].

    A reference may also give its time derivatives with an optional method ``derivatives(t)``:
    (3, 2) for a float t (rows: velocity, acceleration, jerk of [x_ref, y_ref]), (K, 3, 2) for K
    times, or None when it has none; a column of NaN marks an axis without them. Read it with
    :func:`reference_derivatives`, which also accepts a plain callable (no derivatives).
    """

    def __call__(self, t: float) -> np.ndarray:
        """Reference position (2,) at time t."""
        ...


def reference_derivatives(reference: Any, t: float | np.ndarray) -> np.ndarray | None:
    """The reference's velocity, acceleration and jerk at t ((3, 2), or (K, 3, 2) for K times), or None
    when it gives none (no ``derivatives`` method, or the method returns None).
    """
    method = getattr(reference, "derivatives", None)
    if method is None:
        return None
    out = method(t)
    return None if out is None else np.asarray(out, dtype=float)


@dataclass(frozen=True, kw_only=True)
class DesignModel:
    """What a controller may know about the plant when it is designed.

    Attributes:
        params: The rig's parameters (the same object the plant was built from).
        linear: Linearization about hover and its ZOH discretization at ``Ts``
            (from the MuJoCo model unless the user asked otherwise).
        Ts: Sample period [s].
        latency: The latency the scenario declares for its rig (keys ``motor_tau``, ``command_delay``,
            ``measurement_delay``, seconds), or None when no scenario said (a design asked for
            ``latency: scenario`` then refuses).

    """

    params: Params
    linear: LinearModel
    Ts: float
    latency: Mapping[str, float] | None = None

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


#: The execution paths a controller with several logs as its value ``step_path`` (the index into
#: this tuple), slowest first: ``casadi`` (CasADi's function calls and QP interface), ``fused``
#: (compiled work fused around CasADi's QP interface), ``direct`` (compiled code and the QP solver's
#: C API on preallocated buffers). The run's metrics count the samples of each (``step_paths``).
STEP_PATHS: tuple[str, ...] = ("casadi", "fused", "direct")

#: The estimator label of a controller that sets no :attr:`Controller.estimator_label`.
DEFAULT_ESTIMATOR_LABEL = "controller's own, from the measured outputs"
#: The estimator label of a run whose controller is given the true state (a study set-up, not the rig).
TRUTH_LABEL = "truth (study only)"

#: The optional methods a controller may override (see :meth:`Controller.implements`).
OPTIONAL_HOOKS: tuple[str, ...] = ("poles", "export", "observe_true_state", "feedback_law")



@dataclass(frozen=True)
class FeedbackLaw:
    """A linear output-feedback law about hover, as the loop runs it (without saturation).

    With xi the estimated state, p the commands in flight (2 per sample, newest first) and x_I the
    integrators, at each sample (dy: the measurement's deviation from hover):

        e = dy - C xi_pred;  xi_hat = xi_pred + M e;  du = -K [xi_hat; p; x_I]
        xi_pred+ = Phi xi_pred + G [du; p] + L e;  p+ = [du; p[:-2]];  x_I+ = x_I - dy[:n_int]

    Attributes:
        Phi: (n, n). G: (n, 2 (N + 1)). C: (4, n). K: (2, n + 2 N + n_int). L: (n, 4).
        M: (n, 4) the current-form gain (zeros for the predictor form).
        n_int: Integrators (2 for the linear designs, 0 for the NMPC's hover gain).
        Ts: Sample period [s].

    """

    Phi: np.ndarray
    G: np.ndarray
    C: np.ndarray
    K: np.ndarray
    L: np.ndarray
    M: np.ndarray
    n_int: int
    Ts: float

    def system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the law as a discrete system from dy (4) to du (2)."""
        n, m = self.Phi.shape[0], NU
        n_past = self.G.shape[1] // m - 1
        n_p, n_i = m * n_past, self.n_int
        ns = n + n_p + n_i
        Kx, Kp, Ki = self.K[:, :n], self.K[:, n:n + n_p], self.K[:, n + n_p:]
        ny = self.C.shape[0]
        Cu = np.hstack([-Kx @ (np.eye(n) - self.M @ self.C), -Kp, -Ki])
        Du = -Kx @ self.M
        A = np.zeros((ns, ns))
        B = np.zeros((ns, ny))
        G0, Gp = self.G[:, :m], self.G[:, m:]
        A[:n, :n] = self.Phi - self.L @ self.C
        A[:n, n:n + n_p] = Gp
        A[:n] += G0 @ Cu
        B[:n] = self.L + G0 @ Du
        if n_p:
            A[n:n + m] = Cu
            B[n:n + m] = Du
            for i in range(1, n_past):
                A[n + m * i:n + m * (i + 1), n + m * (i - 1):n + m * i] = np.eye(m)
        if n_i:
            A[n + n_p:, n + n_p:] = np.eye(n_i)
            B[n + n_p:, :n_i] = -np.eye(n_i)
        return A, B, Cu, Du


class Controller(ABC):
    """Base class of all controllers (the plugin contract; see ``docs/plugins.md``).

    Subclasses set ``name``, ``presets`` (preset name -> settings mapping) and ``default_preset``,
    and implement :meth:`reset` and :meth:`step`. The constructor receives the design model and the
    settings of the chosen preset (already merged with any overrides); it should validate them and
    raise ``ValueError`` naming the bad key. A subclass that declares ``settings_class`` (a settings
    dataclass built with :mod:`uavrig.validate`) gets them checked by the base constructor, which
    stores the result in ``self.config``.

    Everything else is optional and declared here with its default:

    * ``wants_true_state`` / :meth:`observe_true_state`: a study set-up that needs the true state;
    * ``estimator_label``: the estimator's name in the run's metadata;
    * :meth:`poles`: the design's discrete eigenvalues (``uavrig analyze --ctrl``);
    * :meth:`export`: the design as JSON-friendly data (``uavrig export-controller``);
    * :meth:`info`, :meth:`close`.
    """

    #: Short name: output folders, legends, the scenario's ``controllers:`` key.
    name: ClassVar[str] = ""
    #: Preset name -> settings mapping.
    presets: ClassVar[Mapping[str, Mapping[str, Any]]] = {}
    #: The preset used when none is asked for ("" when the controller has no presets).
    default_preset: ClassVar[str] = ""
    #: One line, shown by ``uavrig list``.
    description: ClassVar[str] = ""
    #: A settings dataclass (fields declared with :func:`uavrig.validate.setting`); its field names are
    #: the accepted setting keys. None: the controller checks ``self.settings`` itself.
    settings_class: ClassVar[type | None] = None

    #: The preset this instance was built from ("" for none); set by :func:`uavrig.registry.build_controller`.
    preset: str = ""
    #: True for a study set-up that is given the true state: the loop then calls
    #: :meth:`observe_true_state` before every :meth:`step` and labels the run's estimator
    #: :data:`TRUTH_LABEL`. May be set per instance in ``__init__`` (from a setting).
    wants_true_state: bool = False
    #: The controller's estimator as the run's ``meta["estimator"]`` reads it; "" gives
    #: :data:`DEFAULT_ESTIMATOR_LABEL`. May be set per instance in ``__init__``.
    estimator_label: str = ""

    def __init__(self, design: DesignModel, settings: Mapping[str, Any]) -> None:
        self.design = design
        self.settings = dict(settings)
        self._info = StepInfo()
        #: The checked settings (an instance of ``settings_class``), or None without one.
        self.config: Any = None
        if self.settings_class is not None:
            from uavrig import validate

            self.config = validate.settings_from(self.settings_class, self.settings,
                                                 owner=self.name or type(self).__name__)

    @classmethod
    def check_settings(cls, settings: Mapping[str, Any], *, Ts: float) -> None:
        """Check the settings before the plant and the design are built (so a bad one is refused at once).

        Called by the closed loop with the merged settings and the sample period. The default checks the
        declared ``settings_class``; a controller with settings of its own kind overrides it. Raise
        ``ValueError`` (or ``TypeError``/``KeyError``) naming the bad key; the constructor checks again.
        """
        if cls.settings_class is not None:
            from uavrig import validate

            validate.settings_from(cls.settings_class, dict(settings), owner=cls.name or cls.__name__)

    @classmethod
    def implements(cls, hook: str) -> bool:
        """True when this class overrides the optional method ``hook`` (one of :data:`OPTIONAL_HOOKS`)."""
        if hook not in OPTIONAL_HOOKS:
            raise ValueError(f"unknown optional hook {hook!r}; optional hooks: {', '.join(OPTIONAL_HOOKS)}")
        return getattr(cls, hook) is not getattr(Controller, hook)

    @abstractmethod
    def reset(self, reference: Reference) -> None:
        """Prepare a run that will track ``reference``; clear estimator and integrator states."""

    @abstractmethod
    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        """One sample: measured outputs y (4,) at time t [s] -> input u = [T, M] (2,)."""

    def info(self) -> StepInfo:
        """What the last :meth:`step` wants logged (the base class returns ``self._info``)."""
        return self._info

    def observe_true_state(self, x: np.ndarray) -> None:
        """The true state x (8,) at the coming step; called before each :meth:`step` when
        :attr:`wants_true_state` is True (a study set-up only). Override it to use the state.
        """
        raise NotImplementedError(f"{self.name or type(self).__name__} sets wants_true_state but does not "
                                  "override observe_true_state(x)")

    def poles(self) -> dict[str, np.ndarray]:
        """Discrete-time eigenvalues of the design by group (e.g. ``{"closed loop": ..., "observer": ...}``).

        Optional: a linear controller overrides it; the default raises ``NotImplementedError``.
        """
        raise NotImplementedError(f"{self.name or type(self).__name__} has no poles()")

    def feedback_law(self) -> FeedbackLaw:
        """The design's linear loop law about hover (a :class:`FeedbackLaw`), for
        ``uavrig analyze --margins``.

        Optional: a linear controller overrides it; the default raises ``NotImplementedError``.
        """
        raise NotImplementedError(f"{self.name or type(self).__name__} has no feedback_law()")

    def export(self) -> dict[str, Any]:
        """The design as JSON-friendly data, with at least ``controller``, ``preset`` and ``Ts``.

        Optional: a fixed-gain controller overrides it; the default raises ``NotImplementedError``.
        """
        raise NotImplementedError(f"{self.name or type(self).__name__} has no export()")

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (solvers, files); called once after the run, also after an error."""
