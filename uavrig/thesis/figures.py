"""The thesis's simulation figures, made again on its configuration: one file per figure number.

Each figure overlays the runs the thesis overlaid (three pole sets, three LQR designs, the comparison
of sec. 2.11) with the project's own plots (:mod:`uavrig.results.plots`), written atomically.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from uavrig.thesis import config

#: Figure number -> (what it shows: "inputs" or "states", the runs as (controller, preset), scenario).
FIGURES: dict[int, tuple[str, tuple[tuple[str, str], ...], str]] = {}
_PP = (("pole-placement", "poles1"), ("pole-placement", "poles2"), ("pole-placement", "poles3"))
_LQR = (("lqr", "design1"), ("lqr", "design2"), ("lqr", "design3-as-run"))
for _n, _sc in ((22, "scenario1"), (24, "scenario2"), (26, "scenario3")):
    FIGURES[_n], FIGURES[_n + 1] = ("inputs", _PP, _sc), ("states", _PP, _sc)
for _n, _sc in ((31, "scenario1"), (33, "scenario2"), (35, "scenario3")):
    FIGURES[_n], FIGURES[_n + 1] = ("inputs", _LQR, _sc), ("states", _LQR, _sc)
FIGURES[41] = ("inputs", (("pole-placement", "poles1"), ("lqr", "design2")), "scenario3")
FIGURES[42] = ("states", (("pole-placement", "poles1"), ("lqr", "design2")), "scenario3")


def runs_needed() -> list[tuple[str, str, str]]:
    """Every (controller, preset, scenario) run the figures use, once each."""
    out: list[tuple[str, str, str]] = []
    for _, runs, sc in FIGURES.values():
        for ctrl, preset in runs:
            if (ctrl, preset, sc) not in out:
                out.append((ctrl, preset, sc))
    return out


def write_figures(folder: Path, model: str, runs: dict[tuple[str, str, str], Any],
                  on_figure: Callable[[int, int], None] | None = None) -> list[Path]:
    """Write ``fig<N>_<inputs|states>_<scenario>.png`` into ``folder`` for every figure of :data:`FIGURES`."""
    import matplotlib.pyplot as plt

    from uavrig.results.plots import plot_inputs, plot_states

    written = []
    for i, (number, (what, which, sc)) in enumerate(sorted(FIGURES.items())):
        results = [runs[(ctrl, preset, sc)] for ctrl, preset in which]
        path = folder / f"fig{number}_{what}_{sc}.png"
        title = f"thesis Fig. {number}: {what} of {sc} ({model} model, thesis loop)"
        fig = (plot_inputs if what == "inputs" else plot_states)(results, path, title=title)
        plt.close(fig)
        written.append(path)
        if on_figure is not None:
            on_figure(i + 1, len(FIGURES))
    return written


def run_for_figures(model: str, have: dict[tuple[str, str, str], Any],
                    on_run: Callable[[int, int], None] | None = None) -> dict[tuple[str, str, str], Any]:
    """The runs of :func:`runs_needed` on ``model`` that ``have`` lacks, added to a copy of it."""
    from uavrig import sim

    out = dict(have)
    todo = [key for key in runs_needed() if key not in out]
    for n, (ctrl, preset, sc) in enumerate(todo):
        out[(ctrl, preset, sc)] = sim.run(config.scenario(sc, model), ctrl, preset=preset, overrides=config.THESIS_LOOP)
        if on_run is not None:
            on_run(n + 1, len(todo))
    return out
