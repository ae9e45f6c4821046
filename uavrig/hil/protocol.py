"""The hardware-in-the-loop wire format, version 1 (docs/hil.md is the full specification).

Every message is one UDP datagram, little-endian, no padding, starting with the same 12-byte header
``<4sBBHI``: magic ``b"UVRG"``, protocol version, message type, flags (reserved: 0, a datagram with
any other value is refused), sequence number. This
module packs and unpacks them and does nothing else (no sockets, no numpy), so a client written from
the specification can be checked against it byte for byte.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from uavrig.errors import LinkError

MAGIC = b"UVRG"
VERSION = 1

HELLO = 1
SETUP = 2
MEASUREMENT = 3
COMMAND = 4
BYE = 5

#: BYE reasons (a uint32 on the wire; docs/hil.md's table).
BYE_DONE = 0  # the server ran every sample (end_reason "completed")
BYE_CLIENT_QUIT = 1  # the client stops (client -> server); the server's answer when the client quit
BYE_SERVER_ERROR = 2  # the server stopped before the end: interrupted (Ctrl-C) or an error of its own
BYE_REFUSED = 3  # the server refuses this client (wrong version, already serving another)
BYE_DIVERGED = 4  # the plant left the rig or its state stopped being finite (end_reason "diverged")
BYE_LINK_LOST = 5  # the server heard nothing from the client for too long (end_reason "link_lost")
BYE_REASONS = {BYE_DONE: "run complete", BYE_CLIENT_QUIT: "client quit", BYE_SERVER_ERROR: "server stopped",
               BYE_REFUSED: "refused", BYE_DIVERGED: "diverged", BYE_LINK_LOST: "link lost"}
#: The BYE reason the server sends for each end_reason of a run (any other: BYE_SERVER_ERROR).
BYE_FOR_END_REASON = {"completed": BYE_DONE, "client_quit": BYE_CLIENT_QUIT, "interrupted": BYE_SERVER_ERROR,
                      "diverged": BYE_DIVERGED, "link_lost": BYE_LINK_LOST}

MODE_LOCKSTEP = 0
MODE_REALTIME = 1

HEADER = struct.Struct("<4sBBHI")
FORMATS: dict[int, struct.Struct] = {
    HELLO: struct.Struct("<4sBBHI32s"),
    SETUP: struct.Struct("<4sBBHIdIdddB3x64s64s64s"),
    MEASUREMENT: struct.Struct("<4sBBHId4d2d"),
    COMMAND: struct.Struct("<4sBBHI2d"),
    BYE: struct.Struct("<4sBBHII"),
}
NAMES = {HELLO: "HELLO", SETUP: "SETUP", MEASUREMENT: "MEASUREMENT", COMMAND: "COMMAND", BYE: "BYE"}
MAX_DATAGRAM = max(f.size for f in FORMATS.values())

OUTPUTS_TEXT = "x:m,y:m,theta:rad,phi:rad"
INPUTS_TEXT = "T_l:N,T_r:N"


class ProtocolError(LinkError, ValueError):
    """A datagram that is not a valid message of this protocol version (the text says why)."""


@dataclass(frozen=True)
class Setup:
    """What the server tells the client after HELLO."""

    Ts: float
    n_samples: int
    thrust_max: float
    a1: float
    watchdog_s: float
    mode: int
    scenario: str
    outputs: str = OUTPUTS_TEXT
    inputs: str = INPUTS_TEXT


@dataclass(frozen=True)
class Message:
    """One decoded message: its type, sequence number and fields (by type, see :func:`decode`)."""

    type: int
    seq: int
    fields: tuple


def _text(b: bytes) -> str:
    return b.split(b"\0", 1)[0].decode("utf-8", "replace")


def _pack(kind: int, seq: int, *fields: object) -> bytes:
    return FORMATS[kind].pack(MAGIC, VERSION, kind, 0, seq & 0xFFFFFFFF, *fields)


def hello(name: str) -> bytes:
    """HELLO from a client calling itself ``name`` (at most 32 UTF-8 bytes are sent)."""
    return _pack(HELLO, 0, name.encode()[:32])


def setup(s: Setup) -> bytes:
    """SETUP, the server's answer to HELLO."""
    return _pack(SETUP, 0, s.Ts, s.n_samples, s.thrust_max, s.a1, s.watchdog_s, s.mode,
                 s.scenario.encode()[:64], s.outputs.encode()[:64], s.inputs.encode()[:64])


def measurement(k: int, t: float, y: tuple[float, ...], r: tuple[float, ...]) -> bytes:
    """MEASUREMENT of sample k at time t: outputs y (4) and the position reference r (2)."""
    return _pack(MEASUREMENT, k, t, *y, *r)


def command(k: int, motors: tuple[float, float]) -> bytes:
    """COMMAND answering sample k: propeller thrusts [T_l, T_r] in N (the server clips them)."""
    return _pack(COMMAND, k, *motors)


def bye(reason: int, seq: int = 0) -> bytes:
    """BYE with a reason code (BYE_*)."""
    return _pack(BYE, seq, reason)


def decode(data: bytes) -> Message:
    """Decode one datagram; ProtocolError says what is wrong with it.

    Fields by type: HELLO (name,), SETUP (Setup,), MEASUREMENT (t, y (4-tuple), r (2-tuple)),
    COMMAND ((T_l, T_r),), BYE (reason,).
    """
    if len(data) < HEADER.size:
        raise ProtocolError(f"{len(data)} bytes, shorter than the {HEADER.size}-byte header")
    magic, version, kind, flags, seq = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError(f"bad magic {magic!r} (expected {MAGIC!r})")
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}, this end speaks {VERSION}")
    fmt = FORMATS.get(kind)
    if fmt is None:
        raise ProtocolError(f"unknown message type {kind}")
    if len(data) != fmt.size:
        raise ProtocolError(f"{NAMES[kind]} of {len(data)} bytes (expected {fmt.size})")
    if flags != 0:
        raise ProtocolError(f"{NAMES[kind]} with flags 0x{flags:04x} (reserved in version {VERSION}: must be 0)")
    v = fmt.unpack(data)[5:]
    if kind == HELLO:
        fields: tuple = (_text(v[0]),)
    elif kind == SETUP:
        fields = (Setup(Ts=v[0], n_samples=v[1], thrust_max=v[2], a1=v[3], watchdog_s=v[4], mode=v[5],
                        scenario=_text(v[6]), outputs=_text(v[7]), inputs=_text(v[8])),)
    elif kind == MEASUREMENT:
        fields = (v[0], tuple(v[1:5]), tuple(v[5:7]))
    elif kind == COMMAND:
        fields = ((v[0], v[1]),)
    else:
        fields = (v[0],)
    return Message(kind, seq, fields)
