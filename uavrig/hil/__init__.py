"""Hardware in the loop: the MuJoCo plant on one side of a UDP link, a controller on the other.

``protocol`` is the wire format (docs/hil.md), ``server`` runs the plant side (``uavrig hil serve``),
``client`` runs a registered controller as the other end (``uavrig hil client``).
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".protocol": (
        "MAGIC", "VERSION", "HELLO", "SETUP", "MEASUREMENT", "COMMAND", "BYE", "BYE_DONE", "BYE_CLIENT_QUIT",
        "BYE_SERVER_ERROR", "BYE_REFUSED", "BYE_DIVERGED", "BYE_LINK_LOST", "BYE_REASONS", "BYE_FOR_END_REASON",
        "MODE_LOCKSTEP", "MODE_REALTIME", "HEADER", "FORMATS", "NAMES", "MAX_DATAGRAM", "OUTPUTS_TEXT",
        "INPUTS_TEXT", "ProtocolError", "Setup", "Message", "hello", "setup", "measurement", "command", "bye",
        "decode"
    ),
    ".server": (
        "FAILSAFES", "PRINTED_BAD", "ServeOptions", "LinkStats", "ClientQuitError", "ServeInterrupted", "serve",
        "Link"
    ),
    ".client": ("HILClientError", "ClientReport", "HeldReference", "handshake", "run_client"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
