"""uavrig: a planar quadrotor with a suspended load on a laboratory rig.

MuJoCo plant, analytic Lagrangian model, linearization and analysis, controller plugins,
scenarios, closed-loop simulation, metrics, plots and offscreen video. docs/architecture.md maps
the subpackages; each one's ``__init__`` lists its public names.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping

from uavrig.params import Params, ParamsError

__all__ = ["Params", "ParamsError", "__version__", "lazy_exports"]
__version__ = "0.1.0"


def lazy_exports(package: str, exports: Mapping[str, tuple[str, ...]]
                 ) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str]]:
    """``__getattr__``, ``__dir__`` and ``__all__`` for a subpackage whose public names live in its modules.

    ``exports`` maps each module (relative, e.g. ``".schema"``) to the public names it defines. A
    name is imported on first use (PEP 562), so importing the package loads none of its modules:
    MuJoCo, CasADi and Matplotlib stay unloaded until a name that needs them is used.
    """
    where = {name: module for module, names in exports.items() for name in names}

    def get(name: str) -> object:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        setattr(sys.modules[package], name, value)
        return value

    def listing() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(where))

    return get, listing, sorted(where)
