"""From a simulated design to a board: the linear controllers as a C99 library (``export_c``)."""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".export_c": ("SOURCES", "DATA_HEADER", "DIMS_HEADER", "DESIGN_JSON", "ExportError", "data_header", "dims_header",
                  "write_library"),
    ".export_nmpc": (
        "SHARED_SOURCES", "GENERATED", "INFO_JSON", "nmpc_functions", "generated_source", "operation_count",
        "hpipm_flops_per_iteration", "write_nmpc_library"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
