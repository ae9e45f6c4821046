"""``uavrig hil client``: any registered controller as the controller end of the HIL link.

The client knows only what the wire tells it (docs/hil.md): it sends HELLO, takes the sample
period and the scenario's name from SETUP, designs the controller for that scenario's parameters,
and answers each MEASUREMENT with a COMMAND of the same sequence number: the controller's [T, M]
mixed to the propeller thrusts [T_l, T_r] (unclipped: the plant side clips, as the motors do).
The reference the controller sees is the one the last MEASUREMENT carried, held (a controller with
preview over a horizon sees it constant).
"""

from __future__ import annotations

import socket
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavrig.errors import LinkError
from uavrig.hil import protocol as wire


class HILClientError(LinkError, RuntimeError):
    """The link could not be set up or was lost (the text says why)."""


@dataclass
class ClientReport:
    """What the client did: samples answered, datagrams it could not decode, how the run ended."""

    answered: int = 0
    bad_packets: int = 0
    end: str = ""
    scenario: str = ""
    controller: str = ""
    warnings: list[str] = field(default_factory=list)  # the design's rig differs from the served one


class HeldReference:
    """The position reference of the last MEASUREMENT, for any t (the link carries no preview)."""

    def __init__(self) -> None:
        self.value = np.zeros(2)

    def __call__(self, t: float) -> np.ndarray:
        """The held reference [x_ref, y_ref] (2,)."""
        return self.value.copy()


def handshake(sock: socket.socket, name: str, timeout: float) -> wire.Setup:
    """Send HELLO every 0.2 s until SETUP arrives (or ``timeout`` seconds pass)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        sock.send(wire.hello(name))
        sock.settimeout(0.2)
        try:
            data = sock.recv(wire.MAX_DATAGRAM + 64)
        except TimeoutError:  # no answer yet: say HELLO again
            continue
        except ConnectionRefusedError:  # nobody listening yet (the kernel says so at once): wait, try again
            time.sleep(0.2)
            continue
        try:
            msg = wire.decode(data)
        except wire.ProtocolError:
            continue
        if msg.type == wire.SETUP:
            return msg.fields[0]
        if msg.type == wire.BYE:
            raise HILClientError(f"the server refused the connection ({wire.BYE_REASONS.get(msg.fields[0], '?')})")
    raise HILClientError(f"no answer from the server within {timeout:g} s")


def run_client(
    controller: str,
    *,
    host: str = "127.0.0.1",
    port: int = 9000,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    scenario: Any = None,
    timeout: float = 10.0,
    idle_timeout: float = 10.0,
) -> ClientReport:
    """Connect to ``uavrig hil serve`` and run ``controller`` until the server says BYE.

    Args:
        controller: Registered name or ``file.py:Class``.
        host: The server's address.
        port: The server's UDP port.
        preset: The controller's preset (as for ``uavrig sim``).
        overrides: Setting overrides (as ``uavrig sim --set``).
        scenario: Scenario to design for (a Scenario, name or YAML); default the name the server sends.
        timeout: Seconds to wait for the server's SETUP.
        idle_timeout: Seconds without any message after which the link counts as lost.

    Raises:
        HILClientError: no server, a refusal, a sample period that differs from the scenario's, or
            a lost link.
    """
    report = ClientReport()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.connect((host, port))
        setup = handshake(sock, f"uavrig {controller}", timeout)
        ctrl = _design(sock, setup, controller, preset, overrides, scenario, report)
        ref = HeldReference()
        ctrl.reset(ref)
        sock.settimeout(idle_timeout)
        try:
            _answer_measurements(sock, ctrl, ref, setup.a1, idle_timeout, report)
        except KeyboardInterrupt:
            sock.send(wire.bye(wire.BYE_CLIENT_QUIT))
            raise
        finally:
            ctrl.close()
    return report


def _quit(sock: socket.socket, error: Exception) -> Exception:
    """Tell the server the client quits (BYE), and give back the error that says why."""
    sock.send(wire.bye(wire.BYE_CLIENT_QUIT))
    return error


def _design(sock: socket.socket, setup: wire.Setup, controller: str, preset: str | None,
            overrides: Mapping[str, Any] | None, scenario: Any, report: ClientReport) -> Any:
    """The controller designed for the served scenario (or ``scenario``), checked against the SETUP: the
    same sample period, measurements only; a rig that differs from the design's is a warning in ``report``.
    """
    from uavrig import sim
    from uavrig.registry import build_controller
    from uavrig.scenario.schema import ScenarioError

    try:
        sc, cls, name, preset_name, settings = sim.resolve(scenario or setup.scenario, controller, preset=preset,
                                                           overrides=overrides)
    except ScenarioError as exc:
        if scenario is None:
            raise _quit(sock, HILClientError(f"the server runs scenario '{setup.scenario}', which is neither a "
                                             f"built-in name nor a file here: give the scenario (--scenario FILE)")
                        ) from exc
        raise _quit(sock, exc) from None
    if abs(sc.Ts - setup.Ts) > 1e-12:
        raise _quit(sock, HILClientError(f"the server samples at Ts = {setup.Ts:g} s, scenario {sc.name} at "
                                         f"{sc.Ts:g} s"))
    try:
        ctrl = build_controller(cls, sim.make_design(sc), preset=preset_name, settings=settings)
    except (ValueError, TypeError, KeyError, ArithmeticError) as exc:
        raise _quit(sock, HILClientError(f"controller '{name}' ({preset_name or 'no preset'}): {exc}")) from exc
    if ctrl.wants_true_state:
        raise _quit(sock, HILClientError(f"controller '{name}' asks for the true state; the link carries "
                                         "measurements only"))
    report.scenario, report.controller = sc.name, name
    for key, served in (("a1", setup.a1), ("thrust_max", setup.thrust_max)):
        mine = float(getattr(sc.params, key))
        if abs(mine - served) > 1e-12 * max(1.0, abs(served)):
            report.warnings.append(f"the server's rig has {key} = {served:g}, the design's ({sc.name}) "
                                   f"{mine:g}: the controller is designed for another rig")
    return ctrl


def _answer_measurements(sock: socket.socket, ctrl: Any, ref: HeldReference, a1: float, idle_timeout: float,
                         report: ClientReport) -> None:
    """Answer each new MEASUREMENT with the controller's COMMAND until BYE (a re-sent one: the same answer)."""
    from uavrig import coords

    last_seq: int | None = None
    last_answer = b""
    while True:
        try:
            data = sock.recv(wire.MAX_DATAGRAM + 64)
        except TimeoutError:
            raise HILClientError(f"no message from the server for {idle_timeout:g} s") from None
        try:
            msg = wire.decode(data)
        except wire.ProtocolError:
            report.bad_packets += 1
            continue
        if msg.type == wire.BYE:
            report.end = wire.BYE_REASONS.get(msg.fields[0], "bye")
            return
        if msg.type != wire.MEASUREMENT:
            continue
        if last_seq is not None and msg.seq <= last_seq:
            if msg.seq == last_seq:  # sent again (our answer may be lost): the same answer
                sock.send(last_answer)
            continue  # an older one, overtaken: nothing to do
        t, y, r = msg.fields
        ref.value = np.array(r, dtype=float)
        u = np.asarray(ctrl.step(t, np.array(y, dtype=float)), dtype=float)
        m = coords.motors_from_input(u, a1)
        last_seq, last_answer = msg.seq, wire.command(msg.seq, (float(m[0]), float(m[1])))
        sock.send(last_answer)
        report.answered += 1
