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
        ServeInterrupted: Ctrl-C during the run (a KeyboardInterrupt carrying the partial run).

    """
    sc = load_scenario(scenario)
    say = log or (lambda text: None)
    stats = LinkStats()
    rng = np.random.default_rng(options.drop_seed)
    rig = _link_rig(sc)
    a1, Ts, dt = sc.params.a1, sc.Ts, rig.dt
    failsafe_u = np.zeros(2) if options.failsafe == "cut" else rig.hover_input
    never_started = interrupted = False
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((options.host, options.port))
        if on_listening is not None:
            on_listening(sock.getsockname()[1])
        setup = wire.setup(wire.Setup(Ts=Ts, n_samples=sc.n_steps, thrust_max=sc.params.thrust_max, a1=a1,
                                      watchdog_s=options.watchdog,
                                      mode=wire.MODE_REALTIME if options.realtime else wire.MODE_LOCKSTEP,
                                      scenario=sc.name))
        client = _await_hello(sock, options.wait, stats, say)
        sock.sendto(setup, client)
        answered: set[int] = set()  # samples whose command was applied or came late
        sends: list[int] = []  # MEASUREMENTs sent, per sample
        answers: dict[int, int] = {}  # COMMANDs received (after the drop hook), per sample
        sent_at: list[float] = []  # wall time of each sample's latest MEASUREMENT
        last_fresh_k: int | None = None  # the sample whose command was the last fresh one; None: none yet
        last_heard = time.monotonic()
        in_failsafe = False
        held = rig.last_command
        t0 = time.monotonic()
        try:
            while not rig.done:
                k, t = rig.k, rig.t
                y, r = rig.measurement, rig.reference
                packet = wire.measurement(k, t, tuple(map(float, y)), tuple(map(float, r)))
                if options.realtime:
                    _sleep_until(t0 + k * Ts)
                sent = time.monotonic()
                sock.sendto(packet, client)
                sends.append(1)
                sent_at.append(sent)
                stats.measurements_sent += 1
                # The first sample waits up to `wait` for the client to be ready (it designs its
                # controller after SETUP), re-sent every 0.5 s in case it was lost; the run's clock
                # starts at its answer. Lockstep re-sends sample k `resends` times, evenly through
                # the command timeout, so that a lost MEASUREMENT or COMMAND is recovered; realtime
                # does not (the next sample is due within Ts).
                first = k == 0
                if first:
                    deadline, every, resends_left = sent + options.wait, 0.5, math.inf
                elif options.realtime:
                    deadline, every, resends_left = sent + 0.8 * Ts, math.inf, 0
                else:
                    every = options.command_timeout / (options.resends + 1)
                    deadline, resends_left = sent + options.command_timeout, options.resends
                next_send = sent + every
                cmd, arrived, quit_ = None, 0.0, False
                while cmd is None and not quit_:
                    now = time.monotonic()
                    if now >= deadline:
                        break
                    if resends_left > 0 and now >= next_send:
                        sock.sendto(packet, client)
                        sends[k] += 1
                        sent_at[k] = now
                        stats.measurements_sent += 1
                        stats.resent += 0 if first else 1
                        resends_left -= 1
                        next_send += every
                        continue
                    wake = min(deadline, next_send) if resends_left > 0 else deadline
                    sock.settimeout(max(wake - now, 1e-4))
                    try:
                        data, addr = sock.recvfrom(wire.MAX_DATAGRAM + 64)
                    except TimeoutError:
                        continue
                    except ConnectionResetError:  # an ICMP error from a client that went away
                        continue
                    now = time.monotonic()
                    if addr != client:
                        stats.bad_datagram(t, f"datagram from {addr[0]}:{addr[1]}, serving {client[0]}:{client[1]}",
                                           say, kind="foreign")
                        _refuse(sock, data, addr)
                        continue
                    try:
                        msg = wire.decode(data)
                    except wire.ProtocolError as exc:
                        stats.bad_datagram(t, str(exc), say)
                        continue
                    last_heard = now
                    if msg.type == wire.HELLO:
                        sock.sendto(setup, client)  # the client missed SETUP
                    elif msg.type == wire.BYE:
                        quit_ = True
                    elif msg.type != wire.COMMAND:
                        stats.bad_datagram(t, f"{wire.NAMES[msg.type]} from the client", say)
                    elif options.drop > 0 and not first and rng.random() < options.drop:
                        stats.dropped += 1
                    elif not all(math.isfinite(v) for v in msg.fields[0]):
                        stats.bad_datagram(t, f"COMMAND {msg.seq} with non-finite thrusts {msg.fields[0]}", say)
                    elif msg.seq > k:  # never sent: not an answer to anything (dropped)
                        stats.out_of_order += 1
                        stats.event(t, "out_of_order", f"command for sample {msg.seq} during sample {k}")
                    else:
                        answers[msg.seq] = answers.get(msg.seq, 0) + 1
                        if msg.seq == k:
                            cmd, arrived = msg.fields[0], now
                        elif msg.seq in answered:
                            # one answer per MEASUREMENT sent is expected (re-sends are answered again)
                            if answers[msg.seq] > sends[msg.seq]:
                                stats.duplicate += 1
                        else:
                            stats.late += 1
                            answered.add(msg.seq)
                            if msg.seq > 0:
                                stats.latencies.append(now - sent_at[msg.seq])
                if quit_:
                    rig.stop("client_quit", f"the client said BYE at t = {t:.3f} s")
                    stats.event(t, "bye", "client quit")
                    break
                if cmd is None and first:  # the client said HELLO, then nothing: no run
                    never_started = True
                    rig.stop("link_lost", f"the client answered no MEASUREMENT within {options.wait:g} s")
                    break
                if cmd is not None:
                    answered.add(k)
                    if first:
                        t0 = arrived  # realtime: sample 1 is due Ts after the client's first answer
                        last_heard = arrived
                    else:  # the first round trip holds the client's start-up: not a latency
                        stats.latencies.append(arrived - sent_at[k])
                    stats.commands_applied += 1
                    last_fresh_k = k
                    if in_failsafe:
                        stats.event(t, "recovered", "fresh command after the failsafe")
                        say(f"recovered at t = {t:.2f} s: a fresh command")
                        in_failsafe = False
                    u = coords.input_from_motors(np.array(cmd, dtype=float), a1)
                    rig.arrival_steps = (int(math.ceil((arrived - sent) / dt - 1e-9))
                                         if options.realtime and not first else 0)
                    rig.arrival_steps = min(rig.arrival_steps, rig.substeps - 1)
                else:
                    stats.missed += 1
                    rig.arrival_steps = 0
                    u = None
                    if time.monotonic() - last_heard > options.give_up:
                        rig.stop("link_lost", f"no packet from the client for {options.give_up:g} s (t = {t:.3f} s)")
                        stats.event(t, "link_lost", "client silent")
                        break
                    # armed by the first command (as an ESC arms): until then the plant holds hover thrust
                    if last_fresh_k is not None and (k - last_fresh_k) * Ts >= options.watchdog - 1e-12:
                        if not in_failsafe:
                            stats.watchdog_trips += 1
                            stats.event(t, "watchdog", f"no fresh command for {(k - last_fresh_k) * Ts:.3f} s: "
                                                       f"failsafe '{options.failsafe}'")
                            say(f"watchdog at t = {t:.2f} s: failsafe '{options.failsafe}'")
                            in_failsafe = True
                        u = failsafe_u
                rig.held_input = held
                # the round trip as the step's compute time (not the first: it holds the client's start-up)
                rig.advance(u, compute_time=(arrived - sent_at[k]) if cmd is not None and not first else math.nan)
                held = rig.last_command
        except KeyboardInterrupt:
            rig.stop("interrupted", f"the server was interrupted at t = {rig.t:.3f} s")
            stats.event(rig.t, "interrupted", "Ctrl-C")
            interrupted = True
        finally:
            reason = wire.BYE_FOR_END_REASON.get(rig.end_reason, wire.BYE_SERVER_ERROR)
            for _ in range(3):  # UDP may lose one
                sock.sendto(wire.bye(reason), client)
    if never_started:
        raise TimeoutError(f"the client '{stats.client}' at {client[0]}:{client[1]} said HELLO but answered no "
                           f"MEASUREMENT within {options.wait:g} s")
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
    result = rig.result(meta)
    result.metrics.update(stats.metrics())
    if interrupted:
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
