"""``uavrig hil serve``: the MuJoCo plant and the scenario's sensor model on one side of a UDP link.

The plant side is the closed loop's own :class:`~uavrig.rig.Rig` (no second simulator); this module
only moves its measurements and commands over the wire (docs/hil.md) and keeps the link honest:

* **lockstep** (default): the plant waits for each sample's command, up to ``command_timeout``
  seconds of wall time, sending the measurement again ``resends`` times in between (a lost
  measurement or command is recovered), then holds the last good command for that sample.
  Reproducible: with a controller that answers every sample, the run equals ``uavrig sim`` with
  that controller.
* **realtime**: sample k starts at wall time t0 + k Ts. The command is applied from the moment it
  arrives (the sample is split there, to the physics step), so the controller's own latency acts on
  the plant as it would on the rig; a command that misses the sample is late and the last one holds.

Sequence numbers detect lost, late, duplicated and out-of-order commands; each is counted, and the
last good command is held (hover thrust before the first). A watchdog, armed by the first command:
no fresh command for ``watchdog`` seconds of plant time ->
the failsafe input (``cut``: both propellers at 0 N, as an ESC's failsafe; ``hover``: hover thrust,
no torque) until a fresh command arrives; each trip is logged. A client silent for ``give_up``
seconds ends the run (``end_reason`` ``"link_lost"``). Every end is told to the client by a BYE
whose reason says why (``protocol.BYE_FOR_END_REASON``).
"""

from __future__ import annotations

import math
import socket
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavrig import coords
from uavrig.errors import LinkError
from uavrig.hil import protocol as wire
from uavrig.realism.rig import make_rig
from uavrig.rig import Rig
from uavrig.scenario.schema import Scenario, load_scenario
from uavrig.validate import Boolean, Choice, Integer, Number, String, check_fields, setting

FAILSAFES: tuple[str, ...] = ("cut", "hover")
PRINTED_BAD = 20  # bad datagrams said on the log before it goes quiet (all are counted and logged)


@dataclass(frozen=True)
class ServeOptions:
    """How the server runs the link (see the module docstring).

    Attributes:
        host, port: Where to listen (port 0: any free port, reported through ``on_listening``).
        realtime: Pace the plant to the wall clock instead of waiting for each command.
        watchdog: Plant time [s] without a fresh command before the failsafe takes over.
        failsafe: ``"cut"`` or ``"hover"``.
        command_timeout: Lockstep: wall time [s] to wait for a sample's command.
        resends: Lockstep: how many times a sample's MEASUREMENT is sent again, evenly through
            ``command_timeout`` (at ``command_timeout / (resends + 1)``, ...), while its command is
            missing, so that a lost MEASUREMENT or COMMAND is recovered.
        give_up: Wall time [s] without any valid packet from the client that ends the run (the
            clock starts at the client's first command).
        wait: Wall time [s] to wait for the client's HELLO, and again, after it, for the client's
            answer to the first MEASUREMENT (it designs its controller in between).
        drop: Test hook: the fraction of received commands thrown away (a lossy link), seeded by
            ``drop_seed`` (from sample 1 on: sample 0 is the start-up handshake).

    """

    host: str = setting("127.0.0.1", String(nonempty=True))
    port: int = setting(9000, Integer(lo=0, hi=65535))
    realtime: bool = setting(False, Boolean())
    watchdog: float = setting(0.1, Number(lo=0.0, lo_open=True, what="plant time, s"))
    failsafe: str = setting("cut", Choice(FAILSAFES))
    command_timeout: float = setting(0.25, Number(lo=0.0, lo_open=True, what="wall time, s"))
    resends: int = setting(2, Integer(lo=0, hi=100))
    give_up: float = setting(2.0, Number(lo=0.0, lo_open=True, what="wall time, s"))
    wait: float = setting(60.0, Number(lo=0.0, lo_open=True, what="wall time, s"))
    drop: float = setting(0.0, Number(lo=0.0, hi=1.0, hi_open=True, what="fraction of the commands"))
    drop_seed: int = setting(0, Integer(lo=0))

    def __post_init__(self) -> None:
        check_fields(self, owner="hil serve")


@dataclass
class LinkStats:
    """What crossed the link; :meth:`metrics` gives the run's link metrics."""

    measurements_sent: int = 0  # every MEASUREMENT datagram, re-sends included
    resent: int = 0  # re-sends of MEASUREMENTs after the first sample's
    commands_applied: int = 0
    missed: int = 0  # samples whose command did not arrive in time
    late: int = 0  # commands that arrived after their sample
    duplicate: int = 0
    out_of_order: int = 0  # commands for a sample not sent yet
    bad: int = 0  # datagrams that are not valid messages, or from another address
    dropped: int = 0  # thrown away by the test hook
    watchdog_trips: int = 0
    latencies: list[float] = field(default_factory=list)  # round trips [s]
    events: list[dict[str, Any]] = field(default_factory=list)
    client: str = ""

    def event(self, t: float, kind: str, text: str) -> None:
        """Log an event (kept for the first 200)."""
        if len(self.events) < 200:
            self.events.append({"t": round(t, 6), "kind": kind, "text": text})

    def bad_datagram(self, t: float, text: str, say: Any, kind: str = "bad") -> None:
        """Count a datagram that is refused, log it, and say it (the first PRINTED_BAD of them)."""
        self.bad += 1
        self.event(t, kind, text)
        if self.bad <= PRINTED_BAD:
            say(f"bad datagram at t = {t:.2f} s: {text}")
        if self.bad == PRINTED_BAD:
            say("(further bad datagrams are counted in packets_bad and logged in meta.json, not printed)")

    def metrics(self) -> dict[str, Any]:
        """The link metrics: packets_lost, packets_late, watchdog_trips, latency_ms {median, p99, max}, ...

        ``latency_ms`` covers every sample's first reply after the start (applied or late), from the
        sample's latest MEASUREMENT; NaN (JSON null) when there is none.
        """
        lat = np.array(self.latencies) * 1e3
        stats = ({"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)), "max": float(lat.max())}
                 if lat.size else {"median": math.nan, "p99": math.nan, "max": math.nan})
        return {
            "packets_lost": self.missed - self.late,
            "packets_late": self.late,
            "packets_duplicate": self.duplicate,
            "packets_out_of_order": self.out_of_order,
            "packets_bad": self.bad,
            "watchdog_trips": self.watchdog_trips,
            "latency_ms": stats,
            "samples_without_command": self.missed,
            "measurements_resent": self.resent,
        }


class _Arrival:
    """A rig whose command takes effect part-way through the sample (realtime arrivals)."""

    arrival_steps = 0  # physics steps into the sample at which this sample's command arrived
    held_input: np.ndarray | None = None  # the input the plant had before this sample's command arrived

    def input_plan(self, u_cmd: np.ndarray) -> list[tuple[int, np.ndarray]]:
        plan = list(super().input_plan(u_cmd))  # type: ignore[misc]
        if self.arrival_steps <= 0 or self.held_input is None:
            return plan
        return [(0, self.held_input)] + [(off + self.arrival_steps, u) for off, u in plan]


def _link_rig(sc: Scenario) -> Rig:
    """The rig :func:`uavrig.realism.rig.make_rig` builds for ``sc``, with realtime arrivals."""
    return make_rig(sc, mixin=_Arrival)


class ClientQuitError(LinkError, RuntimeError):
    """The client said BYE after SETUP and before its first COMMAND: no run took place (none is saved)."""


class ServeInterrupted(KeyboardInterrupt):
    """Ctrl-C during the run: the partial run (``end_reason`` ``"interrupted"``) travels with it.

    Attributes:
        result: The RunResult up to the interruption, link metrics merged.
        stats: The LinkStats.

    """

    def __init__(self, result: Any, stats: LinkStats) -> None:
        super().__init__("the server was interrupted")
        self.result, self.stats = result, stats


def serve(
    scenario: Scenario | str,
    options: ServeOptions = ServeOptions(),  # noqa: B008 - frozen
    *,
    on_listening: Any = None,
    log: Any = None,
) -> tuple[Any, LinkStats]:
    """Run ``scenario`` on the plant side of the link until it completes, diverges or the link is lost.

    Args:
        scenario: A Scenario, built-in name or YAML path.
        options: The link's settings.
        on_listening: Called with the bound port once the socket listens (tests, the CLI's message).
        log: Called with one line of text per notable event (a bad packet, a watchdog trip).

    Returns:
        (the run's RunResult with the link metrics merged into its metrics, the LinkStats).

    Raises:
        TimeoutError: no client said HELLO within ``options.wait`` seconds, or the client that did
            answered no MEASUREMENT within ``options.wait`` seconds after it (no run took place).
        ClientQuitError: the client said BYE before its first COMMAND (no run took place).
        ServeInterrupted: Ctrl-C during the run (a KeyboardInterrupt carrying the partial run).

    """
    sc = load_scenario(scenario)  # the options checked themselves when built (ServeOptions)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((options.host, options.port))
        if on_listening is not None:
            on_listening(sock.getsockname()[1])
        link = Link(sock, _link_rig(sc), sc, options, log=log)
        link.handshake()
        link.run()
    return link.finish()


class Link:
    """One run of the server's side of the link, in named steps (docs/hil.md).

    :meth:`handshake` (HELLO -> SETUP), then per sample :meth:`send` the MEASUREMENT and
    :meth:`await_command` (re-sends, and each datagram through :meth:`classify`), :meth:`apply` a
    command that came or :meth:`watchdog` when none did, and :meth:`advance` the rig; :meth:`finish`
    says BYE's reason and gives the run.
    """

    def __init__(self, sock: socket.socket, rig: Rig, sc: Scenario, options: ServeOptions, *,
                 log: Any = None) -> None:
        self.sock, self.rig, self.options = sock, rig, options
        self.say = log or (lambda text: None)
        self.stats = LinkStats()
        self.rng = np.random.default_rng(options.drop_seed)
        self.a1, self.Ts, self.dt = sc.params.a1, sc.Ts, rig.dt
        self.failsafe_u = np.zeros(2) if options.failsafe == "cut" else rig.hover_input
        self.setup = wire.setup(wire.Setup(Ts=sc.Ts, n_samples=sc.n_steps, thrust_max=sc.params.thrust_max,
                                           a1=sc.params.a1, watchdog_s=options.watchdog,
                                           mode=wire.MODE_REALTIME if options.realtime else wire.MODE_LOCKSTEP,
                                           scenario=sc.name))
        self.client: tuple[str, int] = ("", 0)
        self.answered: set[int] = set()  # samples whose command was applied or came late
        self.sends: list[int] = []  # MEASUREMENTs sent, per sample
        self.answers: dict[int, int] = {}  # COMMANDs received (after the drop hook), per sample
        self.sent_at: list[float] = []  # wall time of each sample's latest MEASUREMENT
        self.last_fresh_k: int | None = None  # the sample whose command was the last fresh one; None: none yet
        self.in_failsafe = False
        self.never_started = self.quit_before_start = self.interrupted = False
        self.held = rig.last_command
        self.last_heard = self.t0 = time.monotonic()

    # ------------------------------------------------------------------ handshake
    def handshake(self) -> None:
        """Wait for the client's HELLO (``options.wait``) and answer it with SETUP."""
        self.client = _await_hello(self.sock, self.options.wait, self.stats, self.say)
        self.sock.sendto(self.setup, self.client)
        self.last_heard = self.t0 = time.monotonic()

    # ------------------------------------------------------------------ the samples
    def run(self) -> None:
        """Every sample until the rig is done (or the client quits, the link is lost, Ctrl-C); then BYE."""
        rig = self.rig
        try:
            while not rig.done and self.sample():
                pass
        except KeyboardInterrupt:
            rig.stop("interrupted", f"the server was interrupted at t = {rig.t:.3f} s")
            self.stats.event(rig.t, "interrupted", "Ctrl-C")
            self.interrupted = True
        finally:
            reason = wire.BYE_FOR_END_REASON.get(rig.end_reason, wire.BYE_SERVER_ERROR)
            for _ in range(3):  # UDP may lose one
                self.sock.sendto(wire.bye(reason), self.client)

    def sample(self) -> bool:
        """One sample: send, wait, apply or hold, step the plant. False when the run ends here."""
        rig, stats = self.rig, self.stats
        k, t = rig.k, rig.t
        first = k == 0
        packet = wire.measurement(k, t, tuple(map(float, rig.measurement)), tuple(map(float, rig.reference)))
        sent = self.send(packet, k)
        cmd, arrived, quit_ = self.await_command(packet, k, t, sent)
        if quit_:
            if first:  # before its first COMMAND: no run took place
                self.quit_before_start = True
            rig.stop("client_quit", f"the client said BYE at t = {t:.3f} s")
            stats.event(t, "bye", "client quit")
            return False
        if cmd is None and first:  # the client said HELLO, then nothing: no run
            self.never_started = True
            rig.stop("link_lost", f"the client answered no MEASUREMENT within {self.options.wait:g} s")
            return False
        if cmd is not None:
            u = self.apply(cmd, arrived, sent, k, t)
        else:
            stats.missed += 1
            rig.arrival_steps = 0
            if time.monotonic() - self.last_heard > self.options.give_up:
                rig.stop("link_lost", f"no packet from the client for {self.options.give_up:g} s (t = {t:.3f} s)")
                stats.event(t, "link_lost", "client silent")
                return False
            u = self.watchdog(k, t)
        self.advance(u, compute_time=(arrived - self.sent_at[k]) if cmd is not None and not first else math.nan)
        return True

    def send(self, packet: bytes, k: int) -> float:
        """Send sample k's first MEASUREMENT (realtime: at its wall time t0 + k Ts); the time it left."""
        if self.options.realtime:
            _sleep_until(self.t0 + k * self.Ts)
        sent = time.monotonic()
        self.sock.sendto(packet, self.client)
        self.sends.append(1)
        self.sent_at.append(sent)
        self.stats.measurements_sent += 1
        return sent

    def await_command(self, packet: bytes, k: int, t: float, sent: float) -> tuple[Any, float, bool]:
        """Wait for sample k's COMMAND: (its thrusts or None, when it arrived, whether the client said BYE).

        The first sample waits up to ``wait`` for the client to be ready (it designs its controller
        after SETUP), re-sent every 0.5 s in case it was lost; the run's clock starts at its answer.
        Lockstep re-sends sample k ``resends`` times, evenly through the command timeout, so that a
        lost MEASUREMENT or COMMAND is recovered; realtime does not (the next sample is due within Ts).
        """
        opts, stats = self.options, self.stats
        first = k == 0
        if first:
            deadline, every, resends_left = sent + opts.wait, 0.5, math.inf
        elif opts.realtime:
            deadline, every, resends_left = sent + 0.8 * self.Ts, math.inf, 0
        else:
            every = opts.command_timeout / (opts.resends + 1)
            deadline, resends_left = sent + opts.command_timeout, opts.resends
        next_send = sent + every
        while True:
            now = time.monotonic()
            if now >= deadline:
                return None, 0.0, False
            if resends_left > 0 and now >= next_send:
                self.sock.sendto(packet, self.client)
                self.sends[k] += 1
                self.sent_at[k] = now
                stats.measurements_sent += 1
                stats.resent += 0 if first else 1
                resends_left -= 1
                next_send += every
                continue
            wake = min(deadline, next_send) if resends_left > 0 else deadline
            self.sock.settimeout(max(wake - now, 1e-4))
            try:
                data, addr = self.sock.recvfrom(wire.MAX_DATAGRAM + 64)
            except TimeoutError:
                continue
            except ConnectionResetError:  # an ICMP error from a client that went away
                continue
            now = time.monotonic()
            verdict = self.classify(data, addr, k, t, now)
            if verdict == "quit":
                return None, 0.0, True
            if verdict is not None:
                return verdict, now, False

    def classify(self, data: bytes, addr: tuple[str, int], k: int, t: float, now: float) -> Any:
        """What one datagram received during sample k is: the sample's command (its thrusts), ``"quit"``
        (the client's BYE), or None (anything else, each counted as docs/hil.md says).
        """
        stats, opts = self.stats, self.options
        if addr != self.client:
            stats.bad_datagram(t, f"datagram from {addr[0]}:{addr[1]}, serving {self.client[0]}:{self.client[1]}",
                               self.say, kind="foreign")
            _refuse(self.sock, data, addr)
            return None
        try:
            msg = wire.decode(data)
        except wire.ProtocolError as exc:
            stats.bad_datagram(t, str(exc), self.say)
            return None
        self.last_heard = now
        if msg.type == wire.HELLO:
            self.sock.sendto(self.setup, self.client)  # the client missed SETUP
        elif msg.type == wire.BYE:
            return "quit"
        elif msg.type != wire.COMMAND:
            stats.bad_datagram(t, f"{wire.NAMES[msg.type]} from the client", self.say)
        elif opts.drop > 0 and k != 0 and self.rng.random() < opts.drop:
            stats.dropped += 1
        elif not all(math.isfinite(v) for v in msg.fields[0]):
            stats.bad_datagram(t, f"COMMAND {msg.seq} with non-finite thrusts {msg.fields[0]}", self.say)
        elif msg.seq > k:  # never sent: not an answer to anything (dropped)
            stats.out_of_order += 1
            stats.event(t, "out_of_order", f"command for sample {msg.seq} during sample {k}")
        else:
            self.answers[msg.seq] = self.answers.get(msg.seq, 0) + 1
            if msg.seq == k:
                return msg.fields[0]
            if msg.seq in self.answered:
                # one answer per MEASUREMENT sent is expected (re-sends are answered again)
                if self.answers[msg.seq] > self.sends[msg.seq]:
                    stats.duplicate += 1
            else:
                stats.late += 1
                self.answered.add(msg.seq)
                if msg.seq > 0:
                    stats.latencies.append(now - self.sent_at[msg.seq])
        return None

    def apply(self, cmd: Any, arrived: float, sent: float, k: int, t: float) -> np.ndarray:
        """Sample k's command, as the input [T, M] the rig gets (realtime: from when it arrived)."""
        stats, rig = self.stats, self.rig
        first = k == 0
        self.answered.add(k)
        if first:
            self.t0 = arrived  # realtime: sample 1 is due Ts after the client's first answer
            self.last_heard = arrived
        else:  # the first round trip holds the client's start-up: not a latency
            stats.latencies.append(arrived - self.sent_at[k])
        stats.commands_applied += 1
        self.last_fresh_k = k
        if self.in_failsafe:
            stats.event(t, "recovered", "fresh command after the failsafe")
            self.say(f"recovered at t = {t:.2f} s: a fresh command")
            self.in_failsafe = False
        steps = int(math.ceil((arrived - sent) / self.dt - 1e-9)) if self.options.realtime and not first else 0
        rig.arrival_steps = min(steps, rig.substeps - 1)
        return coords.input_from_motors(np.array(cmd, dtype=float), self.a1)

    def watchdog(self, k: int, t: float) -> np.ndarray | None:
        """Sample k went without command: the failsafe input once ``watchdog`` s of plant time have
        passed since the last fresh command (armed by the first command, as an ESC arms: until then
        the plant holds hover thrust), else None (the last command holds).
        """
        opts, stats = self.options, self.stats
        if self.last_fresh_k is None or (k - self.last_fresh_k) * self.Ts < opts.watchdog - 1e-12:
            return None
        if not self.in_failsafe:
            stats.watchdog_trips += 1
            stats.event(t, "watchdog", f"no fresh command for {(k - self.last_fresh_k) * self.Ts:.3f} s: "
                                       f"failsafe '{opts.failsafe}'")
            self.say(f"watchdog at t = {t:.2f} s: failsafe '{opts.failsafe}'")
            self.in_failsafe = True
        return self.failsafe_u

    def advance(self, u: np.ndarray | None, *, compute_time: float) -> None:
        """Step the plant one sample with ``u`` (None: the last command holds); the round trip is the
        step's compute time (NaN for the first sample: it holds the client's start-up).
        """
        self.rig.held_input = self.held  # _Arrival: what the plant had before a realtime arrival
        self.rig.advance(u, compute_time=compute_time)
        self.held = self.rig.last_command

    # ------------------------------------------------------------------ the end
    def finish(self) -> tuple[Any, LinkStats]:
        """The run with the link's metrics (see :func:`serve` for what it raises instead)."""
        stats, options, client = self.stats, self.options, self.client
        if self.never_started:
            raise TimeoutError(f"the client '{stats.client}' at {client[0]}:{client[1]} said HELLO but answered "
                               f"no MEASUREMENT within {options.wait:g} s")
        if self.quit_before_start:
            raise ClientQuitError(f"the client '{stats.client}' at {client[0]}:{client[1]} said BYE before "
                                        "its first COMMAND: no run took place")
        meta = {
            "controller": f"hil: {stats.client or 'client'}",
            "controller_spec": f"hil client at {client[0]}:{client[1]}",
            "controller_class": "",
            "preset": "",
            "settings": {},
            "estimator": "the client's own, from the measured outputs",
            "linearization": "",
            "link": {"mode": "realtime" if options.realtime else "lockstep", "watchdog_s": options.watchdog,
                     "failsafe": options.failsafe, "command_timeout_s": options.command_timeout,
                     "resends": options.resends, "give_up_s": options.give_up, "drop": options.drop,
                     "events": stats.events, **stats.metrics()},
        }
        result = self.rig.result(meta)
        result.metrics.update(stats.metrics())
        if self.interrupted:
            raise ServeInterrupted(result, stats)
        return result, stats


def _await_hello(sock: socket.socket, wait: float, stats: LinkStats, say: Any) -> tuple[str, int]:
    deadline = time.monotonic() + wait
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"no client said HELLO within {wait:g} s")
        sock.settimeout(left)
        try:
            data, addr = sock.recvfrom(wire.MAX_DATAGRAM + 64)
        except TimeoutError:
            continue
        except ConnectionResetError:
            continue
        try:
            msg = wire.decode(data)
        except wire.ProtocolError as exc:
            stats.bad_datagram(0.0, f"from {addr[0]}:{addr[1]} before HELLO: {exc}", say)
            if len(data) >= 6 and data[:4] == wire.MAGIC and data[4] != wire.VERSION:
                sock.sendto(wire.bye(wire.BYE_REFUSED), addr)
            continue
        if msg.type == wire.HELLO:
            stats.client = msg.fields[0]
            say(f"client '{msg.fields[0]}' at {addr[0]}:{addr[1]}")
            return addr
        stats.bad_datagram(0.0, f"{wire.NAMES[msg.type]} from {addr[0]}:{addr[1]} before HELLO", say)


def _refuse(sock: socket.socket, data: bytes, addr: tuple[str, int]) -> None:
    """Tell a second client that says HELLO that this server is taken."""
    try:
        if wire.decode(data).type == wire.HELLO:
            sock.sendto(wire.bye(wire.BYE_REFUSED), addr)
    except wire.ProtocolError:
        pass


def _sleep_until(when: float) -> None:
    left = when - time.monotonic()
    if left > 0:
        time.sleep(left)
