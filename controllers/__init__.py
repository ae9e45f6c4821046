"""The built-in controller plugins (installed as ``uavrig.controllers``): ``pole_placement``, ``lqr`` and
``nmpc``, found by name through the ``uavrig.controllers`` entry points. The linear families share the
private modules ``_linear_design`` (pure design functions), ``_linear_law`` (the law run in the loop) and
``_linear`` (settings and the base class); what other packages may use of them is named here.
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    "._linear_design": ("POLE_TOL", "match_poles"),
    "._linear_law": ("LinearDesign", "LinearLaw", "augment"),
    "._linear": ("LinearController", "linear_design"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
