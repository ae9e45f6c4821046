"""The command line (docs/cli.md): ``app`` the entry point and parser, ``common`` what the commands share,
one module per command group (``model``, ``sim``, ``render``, ``identify``, ``deploy``, ``sweep``).
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".app": ("build_parser", "main"),
    ".common": ("CLIError",),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
