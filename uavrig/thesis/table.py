"""Every number the thesis reports that a simulation can give, beside ours: the rows of ``uavrig thesis``.

A row is a plain dict with the keys of :data:`ROW_KEYS`: ``quantity`` (``A_c[5,3]``, ``pole``,
``observer_pole``, ``peak_T``, ``peak_abs_M``, ``min_y``, ``min_y_time``, ``pendulum_quarter_period``),
``scenario`` and ``controller``/``preset`` (or None), ``thesis`` (the printed value, a number or, for a
pole, its printed text; None where the thesis gives none), ``ours``, ``status`` (:data:`STATUSES`)
and ``reason``. Peaks and the y drop come from closed-loop runs of the thesis's configuration
(:mod:`uavrig.thesis.config`) on the analytic plant; ``model="correct"`` gives the same rows on the correct
model, so each number's change is one column (docs/thesis.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from uavrig.thesis import config, designs, printed

ROW_KEYS: tuple[str, ...] = ("quantity", "scenario", "controller", "preset", "thesis", "ours", "status", "reason")
#: matches: to the printed digits; within: inside the stated tolerance (a value read from a figure or stated in
#: round numbers); differs: outside it (the reason says why); no value: the thesis prints no number for it (ours
#: is given for the record); not run: no simulation here gives it.
STATUSES: tuple[str, ...] = ("matches", "within", "differs", "no value", "not run")

#: The runs the table needs: (controller, preset, scenario).
RUNS: tuple[tuple[str, str, str], ...] = (
    ("lqr", "design2", "scenario3"), ("pole-placement", "poles1", "scenario3"),
    ("pole-placement", "poles1", "scenario2"), ("pole-placement", "poles2", "scenario2"),
    ("lqr", "design1", "scenario1"), ("lqr", "design1", "scenario2"), ("lqr", "design1", "scenario3"),
    ("lqr", "design3-as-run", "scenario3"), ("lqr", "design3", "scenario3"),
    ("nmpc", "n4", "scenario3"), ("nmpc", "n8", "scenario3"), ("nmpc", "n30", "scenario3"),
)
#: The NMPC's horizons compared in sec. 2.10.1 (eq. 66).
HORIZONS: tuple[str, ...] = ("n4", "n8", "n30")

#: Reported peaks and where (sec. 2.9.3, 2.10, 2.11): (quantity, controller, preset, scenario, value, tolerance
#: as a fraction, what the thesis says).
PEAKS: tuple[tuple[str, str, str, str, float, float, str], ...] = (
    ("peak_T", "lqr", "design2", "scenario3", 50.0, 0.05, "sec. 2.11: LQR thrust peak T = 50 N"),
    ("peak_abs_M", "lqr", "design2", "scenario3", 1.0, 0.10, "sec. 2.11: LQR torque peak M = 1 N m"),
    ("peak_T", "pole-placement", "poles1", "scenario3", 42.0, 0.15, "sec. 2.11: output feedback T = 42 N"),
    ("peak_abs_M", "pole-placement", "poles1", "scenario3", 0.5, 0.15, "sec. 2.11: output feedback M = 0.5 N m"),
    ("peak_abs_M", "pole-placement", "poles1", "scenario2", 0.18, 0.15,
     "sec. 2.9.3: vertical take-off, torque peak M = 0.18 N m"),
    ("peak_T", "lqr", "design3-as-run", "scenario3", 70.0, 0.15, "sec. 2.10: design 3 'a peak around 70 N'"),
    ("peak_T", "lqr", "design3", "scenario3", 70.0, 0.15, "sec. 2.10: design 3 'a peak around 70 N'"),
    ("peak_T", "nmpc", "n30", "scenario3", 35.0, 0.05, "sec. 2.11: NMPC T = 35 N, its constraint (eq. 64)"),
    ("peak_abs_M", "nmpc", "n30", "scenario3", 0.4, 0.10, "sec. 2.11: NMPC M = 0.4 N m"),
)
#: Reported times of the y drop's lowest point [s] (read as "after approx."): (controller, preset, scenario,
#: value, tolerance [s], what the thesis says).
Y_DROPS: tuple[tuple[str, str, str, float, float, str], ...] = (
    ("pole-placement", "poles2", "scenario2", 0.5, 0.15, "sec. 2.9.3: y drops, 'after approx. 0.5 seconds' rises"),
    ("lqr", "design1", "scenario1", 0.8, 0.15, "sec. 2.10: y goes the wrong way 'during the first 0.8 s'"),
    ("lqr", "design1", "scenario2", 0.8, 0.15, "sec. 2.10: y goes the wrong way 'during the first 0.8 s'"),
    ("lqr", "design1", "scenario3", 0.8, 0.15, "sec. 2.10: y goes the wrong way 'during the first 0.8 s'"),
)
#: Why a number moves with the eigenvectors a multi-input placement is free to choose.
PLACE_REASON = ("a two-input place() has free eigenvectors; MATLAB's and SciPy's choices differ, and the "
                "peaks move with them (docs/thesis.md, 'The placement's free eigenvectors')")


def _row(quantity: str, scenario: str | None, controller: str | None, preset: str | None, thesis: Any,
         ours: Any, status: str, reason: str) -> dict[str, Any]:
    return dict(zip(ROW_KEYS, (quantity, scenario, controller, preset, thesis, ours, status, reason), strict=True))


def _scaled(text: str, factor: float) -> str:
    """A printed pole times ``factor``, written with three decimals ("0.9+0.15j" x 0.2 -> "0.180+0.030j")."""
    re, im, _, _ = printed.parse_pole(text)
    return f"{factor * re:.3f}" + (f"+{factor * im:.3f}j" if "+" in text else "")


def appendix_b_rows(model: str) -> list[dict[str, Any]]:
    """One row per printed entry of Appendix B (A_c, B_c, A_d, B_d; 1-based indices)."""
    lin = designs.design_model(model).linear
    ours = {"A_c": lin.A_c, "B_c": lin.B_c, "A_d": lin.A_d, "B_d": lin.B_d}
    rows = []
    for name, matrix in printed.APPENDIX_B.items():
        for i, line in enumerate(matrix):
            for j, text in enumerate(line):
                v = float(ours[name][i, j])
                d = printed.decimals(text)
                same = abs(printed.round_to(v, d) - float(text)) < 1e-12 and (not text.startswith("-") or v < 0)
                reason = (f"rounds to the printed {d} decimals" if same else
                          f"{v:.4f} does not round to the printed {text}" + (
                              "" if model == "thesis" else ": the correct model (docs/thesis.md, errata)"))
                rows.append(_row(f"{name}[{i + 1},{j + 1}]", None, None, None, float(text), round(v, 6),
                                 "matches" if same else "differs", reason))
    return rows


def pole_rows(model: str) -> list[dict[str, Any]]:
    """The closed-loop poles of every thesis design, the observer poles, and the Kalman filter's (unprinted)."""
    rows = []
    for preset, texts in printed.PLACE_POLES.items():
        ctrl = designs.build("pole-placement", preset, model)
        for text, z in designs.match_printed(ctrl.poles()["closed loop"], texts):
            ours = designs.format_pole(z, text)
            rows.append(_row("pole", None, "pole-placement", preset, text, ours,
                             "matches" if ours == text else "differs",
                             f"requested ({printed.PLACE_EQUATIONS[preset]}) and placed"))
        obs = tuple(_scaled(t, 0.2) for t in texts[:-2])  # the first eight closed-loop poles
        for text, z in designs.match_printed(ctrl.poles()["observer"], obs):
            ours = designs.format_pole(z, text)
            rows.append(_row("observer_pole", None, "pole-placement", preset, text, ours,
                             "matches" if ours == text else "differs",
                             "0.2 x the first eight closed-loop poles (eq. 39, 41, 43), placed"))
    for preset in ("design1", "design2", "design3-as-run", "design3"):
        texts = printed.LQR_POLES[preset.removesuffix("-as-run")]
        eq = printed.LQR_EQUATIONS[preset.removesuffix("-as-run")]
        ctrl = designs.build("lqr", preset, model)
        for text, z in designs.match_printed(ctrl.poles()["closed loop"], texts):
            ours = designs.format_pole(z, text)
            re, im, dr, di = printed.parse_pole(text)
            if ours == text:
                status, reason = "matches", f"{eq}: rounds to the printed digits"
            elif abs(z.real - re) <= 10.0**-dr and abs(abs(z.imag) - im) <= 10.0**-max(di, 1):
                status = "within"
                reason = f"{eq}: one unit of the last printed digit off ({z.real:.5f}{abs(z.imag):+.5f}j)"
            else:
                status = "differs"
                reason = (f"{eq} is not the result of Q3, R3 as printed (eq. 58-59); design3-as-run reproduces it"
                          if preset == "design3" else f"{eq}: {z.real:.5f}{abs(z.imag):+.5f}j")
            rows.append(_row("pole", None, "lqr", preset, text, ours, status, reason))
        kal = designs.sorted_poles(ctrl.poles()["observer"])
        if preset == "design1":  # the same filter for every design: listed once
            for z in kal:
                rows.append(_row("observer_pole", None, "lqr", None, None, f"{z.real:.4f}{abs(z.imag):+.4f}j",
                                 "no value", "the thesis prints no Kalman poles (Q_e = 10 I, R_e = 0.001 I, eq. 50)"))
    return rows


def _compare(value: float, ours: float | None, tol: float) -> tuple[str, float | None]:
    if ours is None or not math.isfinite(ours):
        return "differs", None
    return ("within" if abs(ours - value) <= tol * abs(value) else "differs"), ours


def run_rows(model: str, runs: dict[tuple[str, str, str], Any]) -> list[dict[str, Any]]:
    """The peaks and y drops from the closed-loop runs (``runs``: (controller, preset, scenario) -> RunResult)."""
    rows = []
    for quantity, ctrl, preset, sc, value, tol, said in PEAKS:
        r = runs[(ctrl, preset, sc)]
        status, ours = _compare(value, r.metrics.get(quantity), tol)
        ours = None if ours is None else round(ours, 4)
        detail = f"{said}; tolerance {tol:.0%}"
        if ctrl == "pole-placement":
            detail += f"; {PLACE_REASON}"
        if preset == "design3":
            detail += "; Q3, R3 as printed give a milder design than the one the thesis ran"
        if ctrl == "nmpc" and quantity == "peak_abs_M":
            detail += ("; the same with the true state (estimator: truth); the thesis does not say how its OCP "
                       "discretized the model (here RK4, two steps per sample) or which solver settings it used")
        if r.meta["end_reason"] != "completed":
            status, detail = "differs", f"{detail}; the run {r.meta['end_reason']}: {r.meta['message']}"
        rows.append(_row(quantity, sc, ctrl, preset, value, ours, status, detail))
    for ctrl, preset, sc, value, tol, said in Y_DROPS:
        r = runs[(ctrl, preset, sc)]
        y = r.x[:, 1]
        i = int(np.argmin(y))
        t_min, y_min = float(r.t[i]), float(y[i])
        status = "within" if abs(t_min - value) <= tol else "differs"
        rows.append(_row("min_y_time", sc, ctrl, preset, value, round(t_min, 3), status,
                         f"{said}; tolerance {tol:g} s (a time read from a figure)"))
        rows.append(_row("min_y", sc, ctrl, preset, None, round(y_min, 4), "no value" if y_min < 0 else "differs",
                         "the thesis gives no depth ('significantly'); ours is the lowest y of the run"
                         if y_min < 0 else "y never drops below 0"))
    rows += horizon_rows(runs)
    return rows


def horizon_rows(runs: dict[tuple[str, str, str], Any]) -> list[dict[str, Any]]:
    """Sec. 2.10.1's horizon observations (no numbers): rise times and the swing of N = 4, 8, 30 on scenario 3."""
    said = {
        "rise_time_x": "the shortest horizon gives the slowest x ('a slow response in the horizontal position')",
        "rise_time_y": "the shortest horizon gives the fastest y ('the fastest response in the vertical position')",
        "max_abs_phi": "the shortest horizon swings the load least ('small pendulum oscillations')",
    }
    values: dict[str, dict[str, float]] = {q: {} for q in said}
    for preset in HORIZONS:
        m = runs[("nmpc", preset, "scenario3")].metrics
        values["rise_time_x"][preset] = m["rise_time"]["x"]
        values["rise_time_y"][preset] = m["rise_time"]["y"]
        values["max_abs_phi"][preset] = m["max_abs_phi"]
    rows = []
    for q, text in said.items():
        v = values[q]
        shortest_extreme = (v["n4"] == max(v.values())) if q == "rise_time_x" else (v["n4"] == min(v.values()))
        verdict = "ours agrees" if shortest_extreme else "ours disagrees"
        for preset in HORIZONS:
            rows.append(_row(q, "scenario3", "nmpc", preset, None, None if v[preset] is None else round(v[preset], 4),
                             "no value", f"sec. 2.10.1 gives no number: {text}; {verdict} "
                             f"(N = 4, 8, 30: {', '.join(f'{v[k]:.3g}' for k in HORIZONS)})"))
    return rows


def model_rows(model: str) -> list[dict[str, Any]]:
    """The open-loop facts: the pendulum's quarter period, from which the thesis chose Ts (t_r ~ 0.3 s)."""
    lin = designs.design_model(model).linear
    w = float(np.max(np.abs(np.linalg.eigvals(lin.A_c).imag)))
    quarter = math.pi / (2.0 * w)
    status = "within" if abs(quarter - 0.3) <= 0.05 else "differs"
    return [_row("pendulum_quarter_period", None, None, None, 0.3, round(quarter, 4), status,
                 f"sec. 2.7.2: rise time t_r ~ 0.3 s read from Fig. 11 (tolerance 0.05 s); the pendulum mode at "
                 f"{w:.2f} rad/s (the rig's measured 3.23 rad/s, eq. 17)")]


def run_all(model: str, *, on_run: Callable[[int, int], None] | None = None) -> dict[tuple[str, str, str], Any]:
    """The closed-loop runs of :data:`RUNS` on ``model`` (thesis loop, analytic plant, unlimited actuator)."""
    from uavrig import sim

    out = {}
    for n, (ctrl, preset, sc) in enumerate(RUNS):
        loop = {} if ctrl == "nmpc" else config.THESIS_LOOP  # the NMPC's loop is the thesis's as it is (eq. 65)
        out[(ctrl, preset, sc)] = sim.run(config.scenario(sc, model), ctrl, preset=preset, overrides=loop)
        if on_run is not None:
            on_run(n + 1, len(RUNS))
    return out


def build_rows(model: str = "thesis", *, runs: dict[tuple[str, str, str], Any] | None = None,
               on_run: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Every row of the table for ``model`` ("thesis" or "correct")."""
    if model not in config.MODELS:
        raise ValueError(f"unknown model '{model}' (expected one of {', '.join(config.MODELS)})")
    runs = run_all(model, on_run=on_run) if runs is None else runs
    return appendix_b_rows(model) + model_rows(model) + pole_rows(model) + run_rows(model, runs)


def format_table(rows: list[dict[str, Any]]) -> str:
    """The rows as a markdown table (with the difference ours - thesis where both are numbers)."""
    head = "| quantity | scenario | controller | preset | thesis | ours | difference | status | reason |"
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        diff = ""
        if isinstance(r["thesis"], (int, float)) and isinstance(r["ours"], (int, float)):
            diff = f"{r['ours'] - r['thesis']:+.4g}"
        cells = [r["quantity"], r["scenario"] or "-", r["controller"] or "-", r["preset"] or "-",
                 "-" if r["thesis"] is None else f"{r['thesis']}", "-" if r["ours"] is None else f"{r['ours']}",
                 diff or "-", r["status"], r["reason"]]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)
