"""The run result for a notebook user: a one-line repr, the series written once, figures returned."""

from __future__ import annotations

import numpy as np

from uavrig.results.run import ARRAY_FIELDS, FINE_SERIES, SAMPLE_SERIES, RunResult, sample_log


def _result(k: int = 2001) -> RunResult:
    t = np.arange(k) * 0.01
    return RunResult(
        t=t, x=np.zeros((k, 8)), y=np.zeros((k, 4)), x_hat=np.zeros((k, 8)), x_int=np.zeros((k, 2)),
        reference=np.zeros((k, 2)), u_cmd=np.zeros((k, 2)), u_applied=np.zeros((k, 2)), motors=np.zeros((k, 2)),
        compute_time=np.zeros(k), status=np.array(["ok"] * k), saturated=np.zeros(k, bool), t_fine=t,
        x_fine=np.zeros((k, 8)), reference_fine=np.zeros((k, 2)),
        metrics={"final_error": {"x": 0.0012, "y": -0.0004}},
        meta={"scenario": "scenario3", "controller": "lqr", "preset": "design2", "duration": 20.0,
              "end_reason": "completed", "complete": True, "params": {}},
    )


def test_repr_is_one_short_line():
    text = repr(_result())
    assert "\n" not in text and len(text) < 200, text
    assert text.startswith("RunResult('scenario3', 'lqr / design2', 2001 samples, 20.00 of 20 s, completed")


def test_the_series_are_declared_once():
    assert SAMPLE_SERIES + FINE_SERIES == ARRAY_FIELDS
    assert ARRAY_FIELDS[:3] == ("t", "x", "y") and "values" not in ARRAY_FIELDS
    log = sample_log(5)
    assert set(log) == set(SAMPLE_SERIES) - {"status"}
    assert log["x"].shape == (5, 8) and log["saturated"].dtype == bool and log["t"].shape == (5,)


def test_figures_are_returned_without_a_file(tmp_path):
    from matplotlib.figure import Figure

    from uavrig.results import plots

    res = _result(201)
    for fn in (plots.plot_states, plots.plot_inputs):
        fig = fn(res, None)
        assert isinstance(fig, Figure)
        assert fn([res, res], tmp_path / f"{fn.__name__}.png") is not None
        assert (tmp_path / f"{fn.__name__}.png").stat().st_size > 10_000


def test_the_inputs_figure_zooms_on_the_transient_and_names_its_lines():
    from matplotlib.colors import to_hex

    from uavrig.results import plots

    res = _result(401)  # 4 s at 10 ms
    u = np.tile([9.0, 0.0], (401, 1))
    u[:30, 0] = np.linspace(30.0, 9.0, 30)  # all the action in the first 0.3 s
    u[:30, 1] = 0.5 * np.sin(np.linspace(0, 6, 30))
    res.u_applied = res.u_cmd = u
    res.motors = np.stack([(u[:, 0] - u[:, 1] / 0.2) / 2, (u[:, 0] + u[:, 1] / 0.2) / 2], axis=1)
    fig = plots.plot_inputs(res, None)
    assert len(fig.axes) == 6  # a second column: the transient
    zoom = fig.axes[1]
    assert zoom.get_xlim()[1] <= 2.0 and zoom.get_xlim()[1] >= 0.3
    labels = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert any("T limit" in s for s in labels) and "hover thrust" in labels and "left motor" in labels
    motors = fig.axes[4]
    colours = {line.get_label(): to_hex(line.get_color()) for line in motors.get_lines()}
    assert colours["left motor"] != colours["right motor"]
    # a run whose action is spread over its whole time gets no zoomed column
    res.u_applied = res.u_cmd = np.stack([9.0 + np.sin(np.linspace(0, 20, 401)), np.zeros(401)], axis=1)
    assert len(plots.plot_inputs(res, None).axes) == 3
