"""The rig: the plant side of the closed loop, stepped one controller sample at a time.

A :class:`Rig` owns everything of a run except the controller: the MuJoCo :class:`~uavrig.model.plant.Plant`,
the scenario's sensor model and the run's one seeded ``np.random.Generator``, the load disturbances,
the reference, the per-sample log and the fine log of the true state, the divergence and far-outside
checks, the plant's events, and building the :class:`~uavrig.results.run.RunResult` with its metrics.
Whoever drives it supplies one command per sample:

* :func:`uavrig.sim.run` drives it with a controller (timing ``step``, checking the plugin contract);
* a Gymnasium environment drives it with an action per ``env.step``;
* a hardware-in-the-loop server drives it with commands received over the network (``advance(None)``
  holds the last command when none arrived; :attr:`Rig.hover_input` is a defined safe input).

One sample, k -> k + 1 (t_k = k Ts)::

    rig = Rig(scenario)                    # or Rig(scenario, plant) to reuse a compiled plant
    y = rig.reset()                        # y_0; rig.t, rig.k, rig.true_state, rig.reference
    while not rig.done:
        u = my_controller(rig.t, y)        # anything: a controller, a policy, a UDP packet
        out = rig.advance(u, info=..., compute_time=...)
        y = rig.measurement                # y_{k+1} (when not out.done)
    result = rig.result(meta)              # RunResult with metrics; meta adds to the rig's own

``advance(u_cmd)`` logs sample k (true state, measurement, reference, command, what the clipped motors
give, the controller's StepInfo if any), turns the command into the plant's input, holds it for one
period Ts = n physics steps while the disturbances act and the fine log is taken (every 10 ms at most),
then checks the state and, unless the run has ended, takes the measurement y_{k+1}. It returns an
:class:`Outcome`: whether the run ended and why (``end_reason`` ``"completed"`` after the last sample,
``"diverged"`` on a non-finite input, the plant's DivergenceError or a state far outside the rig).
:meth:`Rig.stop` ends a run from outside (``"controller_error"``, a client that went away, ...).

Two seams, each one method, are where models of a real rig go (subclass or replace them):

* :meth:`Rig.input_plan`: where the command becomes the applied input. It returns the input changes
  within the sample as ``(physics step offset, u)`` pairs; the default applies the command at once,
  ``[(0, u_cmd)]``. A command transport delay d returns ``[(0, previous), (round(d / dt), u_cmd)]``
  (the sample is split at d; an offset at or past the sample's end is not applied in this sample, so a
  delay longer than Ts keeps the command for a later sample's plan); a safety supervisor returns its
  safe input instead of the command. The plan is made once per sample (its side effects happen once).
  Each entry goes through the plant's mixer and motor clip (counted).
* :meth:`Rig.output_to_measurement`: where the true output becomes the measurement, once per sample,
  in sample order (the sensor model's noise draws come from the run's generator here). Measurement
  delay (a buffer of past true outputs) and dropout (hold the last value) go here. The true output it
  is given is MuJoCo's sensor reading, which ``mj_step`` takes at the start of its last step: the
  outputs one physics step (1 ms) before t_k, while ``true_state`` is the state at t_k.

Speed: away from the travel limits each 10 ms fine-log chunk is one ``mj_step(m, d, nstep)`` call,
checked once per sample from MuJoCo's counters; near a limit (or when a check fails) the sample is
stepped again from a snapshot one physics step at a time, with the same result bit for bit
(:meth:`Rig._integrate`; :attr:`Rig.one_call_samples` and :attr:`Rig.stepped_samples` count the two).

Actuator dynamics (a motor lag) belong to the plant model itself (MuJoCo's actuator dynamics, e.g. a
first-order filter on the control), so that they are integrated at the physics step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from uavrig import __version__, coords
from uavrig.controller import StepInfo
from uavrig.model.plant import DivergenceError, Plant
from uavrig.params import FAR_TRAVEL
from uavrig.results import metrics
from uavrig.results.run import RunResult, sample_log, to_jsonable
from uavrig.scenario import shaping
from uavrig.scenario.schema import Scenario, load_scenario

FINE_INTERVAL = 0.01  # [s] the fine log is at least this dense
FAR_ANGLE = math.pi  # [rad] |theta| or |phi| beyond half a turn: the rig has toppled
FAR_RATE = 50.0  # [m/s, rad/s] no physical motion of this rig is that fast

LIMIT_GUARD = 0.05  # [m] the one-call path is taken only this far (or farther) from a travel limit
MAX_ACCEL = 4000.0  # [m/s^2] the acceleration that LIMIT_GUARD assumes the trolley never reaches

_QPOS_QVEL = int(mujoco.mjtState.mjSTATE_QPOS) | int(mujoco.mjtState.mjSTATE_QVEL)
_NAN8 = np.full(coords.NX, np.nan)
_NAN2 = np.full(2, np.nan)


@dataclass(frozen=True)
class Outcome:
    """What :meth:`Rig.advance` did.

    Attributes:
        done: The run has ended (no further sample).
        end_reason: ``""`` while running; ``"completed"``, ``"diverged"``, or what :meth:`Rig.stop` was given.
        message: What happened, when the run ended early.

    """

    done: bool
    end_reason: str = ""
    message: str = ""


_RUNNING = Outcome(False)


class Rig:
    """The plant side of the closed loop for one scenario (see the module docstring).

    Args:
        scenario: A resolved Scenario, or a built-in scenario name or YAML path.
        plant: A plant to use (it is reset to the scenario's initial state); by default one is built
            from the scenario's parameters, physics step and integrator (rig only, no scene).

    """

    _replay_always = False  # tests: step every sample again from its snapshot (the replay must change nothing)

    def __init__(self, scenario: Scenario | str, plant: Plant | None = None) -> None:
        self.scenario = sc = load_scenario(scenario)
        self.plant = plant if plant is not None else make_plant(sc)
        self.Ts = sc.Ts
        self.dt = self.plant.timestep
        self.substeps = sc.substeps
        self.n_steps = sc.n_steps
        n_sub, dt = self.substeps, self.dt
        self.stride = max(d for d in range(1, n_sub + 1) if n_sub % d == 0 and d * dt <= FINE_INTERVAL + 1e-12)
        # load pushes on the physics-step grid: [first step, end step) and the force
        self._spans = [(int(round(d.t / dt)), int(round((d.t + d.duration) / dt)), np.array(d.force))
                       for d in sc.disturbances]
        self._edge_set = {n for s in self._spans for n in s[:2]}
        self._edges = sorted(self._edge_set)
        self.chunks = n_sub // self.stride  # fine-log points per sample
        m = self.plant.model
        self._nq = m.nq
        self._fine = np.empty((self.n_steps * self.chunks + 1, m.nq + m.nv))  # [qpos, qvel] per fine point
        self._fine_rows = list(self._fine)  # row views, made once
        self._m, self._d = m, self.plant.data
        self._snap = np.empty_like(self.plant.snapshot())
        # the travel-limit guard of the one-call path (see _integrate)
        self._guard = max(LIMIT_GUARD, MAX_ACCEL * (self.stride * dt) ** 2 / 8)
        self._limit = sc.params.travel - self._guard
        lq = self.plant.limit_qpos
        contiguous = np.array_equal(lq, np.arange(lq.min(), lq.min() + lq.size))
        self._lq = slice(int(lq.min()), int(lq.min()) + lq.size) if contiguous else lq
        self._abs = np.empty((self.chunks, m.nq + m.nv))
        self.reset()

    # --- state of the run --------------------------------------------------------------------------

    def reset(self) -> np.ndarray:
        """Start the run again: plant at the scenario's x0, generator at its seed, logs cleared.

        Returns:
            The first measurement y_0 (4,).

        """
        sc, K = self.scenario, self.n_steps
        self.rng = np.random.default_rng(sc.seed)
        self.plant.reset(np.array(sc.x0))
        self.k = 0
        self.t = 0.0
        self.end_reason, self.message = "", ""
        self.one_call_samples = 0  # samples run as one mj_step(nstep) call per fine-log chunk
        self.stepped_samples = 0  # samples stepped one physics step at a time (near a travel limit, or a check failed)
        self._last_cmd = np.array(self.scenario.params.u_hover, dtype=float)
        # the per-sample log (K rows, filled up to self._n)
        self._n = 0
        self._log = sample_log(K)  # every RunResult series on the sample grid but status (kept as a list)
        self._status: list[str] = []
        self._infos: list[dict[str, float]] = []
        # the fine log: the initial state, then every `stride` physics steps (rows 0.._nf-1 of _fine)
        self._record_fine(0)
        self._nf = 1
        self._clear = self._clear_of_limits(0)
        self._arrive()
        return self.measurement

    def _record_fine(self, i: int) -> None:
        mujoco.mj_getState(self._m, self._d, self._fine_rows[i], _QPOS_QVEL)  # [qpos, qvel] into row i

    def _arrive(self) -> None:
        """At sample k: read the true state, take the measurement, evaluate the reference."""
        self.t = round(self.k * self.Ts, 12)  # no round-off tails in logs and metrics (0.15, not 0.15000000000000002)
        if self.k == 0:
            self._x = self.plant.state()
        self._y = self.output_to_measurement(self.plant.measure())
        self._r = np.asarray(self.scenario.reference(self.t), dtype=float)

    @property
    def done(self) -> bool:
        """True when the run has ended (completed, diverged or stopped)."""
        return bool(self.end_reason)

    @property
    def measurement(self) -> np.ndarray:
        """The measurement y_k (4,) [x, y, theta, phi] at the current sample (a copy)."""
        return self._y.copy()

    @property
    def true_state(self) -> np.ndarray:
        """The true state x_k (8,) at the current sample (a copy)."""
        return self._x.copy()

    @property
    def reference(self) -> np.ndarray:
        """The reference r_k = [x_ref, y_ref] (2,) at the current sample (a copy)."""
        return self._r.copy()

    @property
    def last_command(self) -> np.ndarray:
        """The last command given to :meth:`advance` (hover thrust before the first one)."""
        return self._last_cmd.copy()

    @property
    def hover_input(self) -> np.ndarray:
        """The input that holds the rig at rest, [T_hover, 0] (2,): a defined safe input."""
        return np.array(self.scenario.params.u_hover, dtype=float)

    # --- the two seams -----------------------------------------------------------------------------

    def input_plan(self, u_cmd: np.ndarray) -> Sequence[tuple[int, np.ndarray]]:
        """Where the command becomes the applied input: the input changes within this sample.

        Args:
            u_cmd: The (finite) command [T, M] (2,) for sample k.

        Returns:
            ``(offset, u)`` pairs, offsets in physics steps from the sample's start, increasing, the
            first at 0: each ``u`` is applied (mixed, clipped) at its offset and held until the next.
            The default applies the command at once.

        """
        return [(0, u_cmd)]

    def output_to_measurement(self, y_true: np.ndarray) -> np.ndarray:
        """Where the true output becomes the measurement: y_k (4,) from the true outputs (4,).

        Called once per sample, in order; the default is the scenario's sensor model (noise from
        the run's generator, then quantization).
        """
        return self.scenario.sensors.measure(y_true, self.rng)

    # --- one sample --------------------------------------------------------------------------------

    def advance(
        self,
        u_cmd: np.ndarray | Sequence[float] | None,
        *,
        info: StepInfo | None = None,
        compute_time: float = math.nan,
    ) -> Outcome:
        """Log sample k, apply the command and hold it for Ts; arrive at sample k + 1.

        Args:
            u_cmd: The command [T, M] (2,); ``None`` holds the last command (hover thrust before the first).
            info: The controller's StepInfo for this sample (estimate, integrator, status, values) to log.
            compute_time: Wall time the command took [s], logged as ``compute_time``.

        Returns:
            Whether the run has ended, and why.

        Raises:
            RuntimeError: when the run has already ended.
            ValueError: when the command is not two numbers.

        """
        if self.end_reason:
            raise RuntimeError(f"the run has ended ({self.end_reason}); reset() starts it again")
        u = self._last_cmd.copy() if u_cmd is None else np.array(u_cmd, dtype=float)
        if u.shape != (coords.NU,):
            raise ValueError(f"command must be [T, M] of shape (2,), got shape {u.shape}")
        self._last_cmd = u
        plant, k = self.plant, self.k
        clips_before = plant.events.motor_clips
        u0, u1 = u.tolist()
        plan = list(self.input_plan(u.copy())) if math.isfinite(u0) and math.isfinite(u1) else []
        u_app = plant.apply(np.asarray(plan[0][1], dtype=float)) if plan else None

        log = self._log
        log["t"][k] = self.t
        log["x"][k] = self._x
        log["y"][k] = self._y
        log["x_hat"][k] = _NAN8 if info is None or info.x_hat is None else np.asarray(info.x_hat, float).reshape(8)
        log["x_int"][k] = _NAN2 if info is None or info.x_int is None else np.asarray(info.x_int, float).reshape(2)
        log["reference"][k] = self._r
        log["u_cmd"][k] = u
        log["u_applied"][k] = _NAN2 if u_app is None else u_app
        log["motors"][k] = _NAN2 if u_app is None else plant.applied_motors
        log["compute_time"][k] = compute_time
        log["saturated"][k] = plant.events.motor_clips > clips_before
        self._status.append("ok" if info is None else getattr(info.status, "value", str(info.status)))
        self._infos.append({} if info is None else {str(key): float(v) for key, v in info.values.items()})
        self._n = k + 1
        if u_app is None:
            return self.stop("diverged",
                             f"controller returned a non-finite input u = {u.tolist()} at t = {self.t:.3f} s")

        try:
            self._integrate(k, plan[1:], clips_before)
        except DivergenceError as exc:
            return self.stop("diverged", str(exc))
        self.k = k + 1
        self.t = round(self.k * self.Ts, 12)
        self._x = self.plant.state()
        far = far_outside(self._x, self.scenario.params.travel)
        if far:
            when = self._fine_time(self._nf - 1)
            return self.stop("diverged", f"state far outside the rig at t = {when:.3f} s: {far}")
        if self.k >= self.n_steps:
            return self.stop("completed", "")
        self._arrive()
        return _RUNNING

    def _integrate(self, k: int, later: Sequence[tuple[int, np.ndarray]], clips_before: int) -> None:
        """Hold the input over sample k: physics steps in fine-log chunks, cut at force and input edges.

        Where nothing is near a travel limit, each chunk is one ``mj_step(m, d, nstep)`` call and the
        checks run once for the sample: every fine point finite, MuJoCo's warning counters, no
        constraint row, and every fine point farther than the guard (5 cm) from a travel limit, which
        cannot be crossed between two fine points 10 ms apart without an acceleration above 4000 m/s^2
        (:data:`MAX_ACCEL`). Otherwise (or when a check fails) the sample is stepped again from a
        snapshot one physics step at a time with the per-step limit count and the per-chunk checks.
        Both ways run the same MuJoCo steps: the results are the same bit for bit.
        """
        plant = self.plant
        n0 = k * self.substeps
        inputs = {n0 + int(off): np.asarray(u, dtype=float) for off, u in later}
        edges = sorted(set(self._edges) | set(inputs)) if inputs else self._edges
        limit = self._limit
        nf, nc = self._nf, self.chunks
        if self._clear:
            plant.snapshot_into(self._snap)
            # apply() replaces applied_motors, never edits it in place: holding the reference is safe
            motors, clips = plant.applied_motors, plant.events.motor_clips
            self._chunks(n0, edges, inputs, k, clips_before, checked=False)
            a = np.abs(self._fine[nf:nf + nc], out=self._abs)
            # all finite (NaN and inf fail the first comparison), clear of the limits, no constraint, no bad qacc
            if (a.max() < math.inf and a[:, self._lq].max() < limit and not plant.data.nefc
                    and not plant.bad_acceleration and not self._replay_always):
                plant.collect_warnings()
                self._nf = nf + nc
                self.one_call_samples += 1
                return
            plant.restore(self._snap, motors, clips)
        self.stepped_samples += 1
        self._chunks(n0, edges, inputs, k, clips_before, checked=True)
        self._clear = self._clear_of_limits(self._nf - 1)

    def _clear_of_limits(self, i: int) -> bool:
        """Whether fine point i is farther than the guard from both travel limits."""
        return bool(np.max(np.abs(self._fine[i, self._lq])) < self._limit)

    def _chunks(self, n0: int, edges: Sequence[int], inputs: Mapping[int, np.ndarray], k: int, clips_before: int,
                *, checked: bool) -> None:
        plant, stride, edge_set, spans = self.plant, self.stride, self._edge_set, self._spans
        step = plant.step if checked else plant.step_unchecked
        nf = self._nf
        hi = n0 + self.substeps
        cut = any(n0 < e < hi for e in edges) or n0 in edge_set or n0 in inputs
        for j in range(self.chunks):
            a, b = n0 + j * stride, n0 + (j + 1) * stride
            if not cut:
                step(stride)
            else:
                for c in [e for e in edges if a < e < b] + [b]:
                    if a in edge_set:  # the force changes only at an edge and is held by the plant
                        plant.set_load_force(_force_at(spans, a))
                    if a in inputs:
                        self._apply_later(k, inputs[a], clips_before)
                    step(c - a)
                    a = c
            self._record_fine(nf + j)
            if checked:
                self._nf = nf + j + 1

    def _fine_time(self, i: int) -> float:
        return round(i * self.stride * self.dt, 12)

    def _apply_later(self, k: int, u: np.ndarray, clips_before: int) -> None:
        """An input change inside the sample (from :meth:`input_plan`): the log shows the last one."""
        self._log["u_applied"][k] = self.plant.apply(u)
        self._log["motors"][k] = self.plant.motors
        self._log["saturated"][k] = self.plant.events.motor_clips > clips_before

    def stop(self, end_reason: str, message: str = "") -> Outcome:
        """End the run now (the samples logged so far are the result).

        Args:
            end_reason: Why, e.g. ``"controller_error"``; ``"completed"`` only for a whole run.
            message: What happened.

        """
        if not end_reason:
            raise ValueError("end_reason must be given")
        if not self.end_reason:
            self.end_reason, self.message = end_reason, message
        return Outcome(True, self.end_reason, self.message)

    def _reference_fine(self, nf: int) -> np.ndarray:
        """The reference at each fine point (F, 2): r_0 first, then r_k for the points of sample k."""
        ref = self._log["reference"]
        if self._n == 0:
            return np.empty((0, 2)) if nf == 0 else np.array([self._r])
        rows = np.concatenate([[0], np.arange(nf - 1) // self.chunks])
        return ref[rows].copy()

    # --- the result --------------------------------------------------------------------------------

    @property
    def samples(self) -> int:
        """Number of samples logged so far."""
        return self._n

    def result(self, meta: Mapping[str, Any] | None = None) -> RunResult:
        """The run so far as a RunResult with metrics.

        Args:
            meta: Entries added to the rig's own meta (controller, preset, settings, estimator, ...);
                the rig's own keys (scenario, params, Ts, seed, complete, end_reason, message, events, ...)
                are the rig's facts and are not replaced.

        """
        sc, n, nf, ev = self.scenario, self._n, self._nf, self.plant.events
        end_reason = self.end_reason or "stopped"
        keys = sorted({key for d in self._infos for key in d})
        values = {key: np.array([d.get(key, np.nan) for d in self._infos], dtype=float) for key in keys}
        own = {
            "scenario": sc.name,
            "scenario_source": sc.source,
            "scenario_data": to_jsonable(sc.raw),
            "params": sc.params.to_dict(),
            "Ts": self.Ts,
            "physics_timestep": self.dt,
            "integrator": sc.integrator,
            "plant": sc.plant,
            "motor_limit": sc.motor_limit,
            "seed": sc.seed,
            "complete": end_reason == "completed",
            "end_reason": end_reason,
            "message": self.message,
            "duration": sc.duration,
            "reference_shaping": shaping.describe(sc.reference),
            "events": {
                "motor_clips": ev.motor_clips,
                "limit_steps": ev.limit_steps,
                "limit_joints": sorted(ev.limit_joints),
                "first_limit_time": ev.first_limit_time,
                "warnings": dict(ev.warnings),
            },
            "uavrig_version": __version__,
        }
        full = {**own, **{k: v for k, v in (meta or {}).items() if k not in own}}
        log = self._log
        result = RunResult(
            **{name: arr[:n].copy() for name, arr in log.items()},
            status=np.array(self._status, dtype=str),
            t_fine=np.array([self._fine_time(i) for i in range(nf)], dtype=float),
            x_fine=_states(self._fine[:nf], self._nq),
            reference_fine=self._reference_fine(nf),
            values=values,
            meta=full,
        )
        result.metrics = metrics.compute(result)
        return result


def make_plant(scenario: Scenario | str, *, motor_tau: float | None = None) -> Plant:
    """The plant a scenario runs on: its parameters, physics step, integrator and motor lag (rig only, no scene).

    The one place where a run's plant is built: MuJoCo's, or the analytic model's with ``plant: analytic``.
    ``motor_tau`` [s] replaces the scenario's motor lag, for a rig given other realism settings.
    """
    sc = load_scenario(scenario)
    if sc.plant != "mujoco":  # ``plant: analytic``: the Lagrangian model integrated directly (no motor lag)
        from uavrig.model.analytic_plant import make_plant as analytic_plant  # CasADi only for such a run

        return analytic_plant(sc.params, plant=sc.plant, timestep=sc.physics_timestep, integrator=sc.integrator,
                              motor_limit=sc.motor_limit)
    tau = sc.realism.motor_tau if motor_tau is None else motor_tau
    return Plant(sc.params, timestep=sc.physics_timestep, integrator=sc.integrator, scene=False, motor_tau=tau)


def _states(z: np.ndarray, nq: int) -> np.ndarray:
    """Thesis states (F, 8) from rows [qpos, qvel] (F, nq + nv), each exactly as ``coords.state_from_mujoco``.

    The map is x = z with phi = qpos[2] + qpos[3] and phid = qvel[2] + qvel[3] (coords.MJ_TO_STATE); the
    matrix product gives these sums and no -0.0 (its sums start from +0.0), hence the ``+ 0.0``. Rows
    with a non-finite entry (where 0 * inf matters) go through the function itself.
    """
    if nq != 4 or z.shape[1] != coords.NX:
        return np.array([coords.state_from_mujoco(r[:nq], r[nq:]) for r in z]).reshape(len(z), coords.NX)
    out = z.copy()
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged run's last rows; as the matrix product
        out[:, 3] = z[:, 2] + z[:, 3]
        out[:, 7] = z[:, 6] + z[:, 7]
    out += 0.0
    bad = ~np.isfinite(z).all(axis=1)
    for i in np.flatnonzero(bad):
        out[i] = coords.state_from_mujoco(z[i, :nq], z[i, nq:])
    return out


def _force_at(spans: Sequence[tuple[int, int, np.ndarray]], n: int) -> np.ndarray | None:
    f = sum((s[2] for s in spans if s[0] <= n < s[1]), np.zeros(2))
    return f if np.any(f) else None


def far_outside(x: np.ndarray, travel: float) -> str:
    """'' when the state (8,) is plausible for the rig, otherwise what is wrong with it."""
    v = x.tolist()
    lim = travel + FAR_TRAVEL
    if (abs(v[2]) <= FAR_ANGLE and abs(v[3]) <= FAR_ANGLE and abs(v[0]) <= lim and abs(v[1]) <= lim
            and max(abs(r) for r in v[4:]) <= FAR_RATE):
        return ""  # plausible (and finite: a NaN fails every comparison)
    if not np.all(np.isfinite(x)):
        return "non-finite state"
    if abs(x[2]) > FAR_ANGLE or abs(x[3]) > FAR_ANGLE:
        return f"theta = {x[2]:.2f} rad, phi = {x[3]:.2f} rad (beyond half a turn)"
    if np.any(np.abs(x[4:]) > FAR_RATE):
        return f"rates {np.round(x[4:], 1).tolist()} beyond {FAR_RATE:g}"
    if abs(x[0]) > travel + FAR_TRAVEL or abs(x[1]) > travel + FAR_TRAVEL:
        return f"position ({x[0]:.2f}, {x[1]:.2f}) m far beyond the travel of +-{travel:g} m"
    return ""


__all__ = ["Rig", "Outcome", "far_outside", "FINE_INTERVAL"]
