"""The run result for a notebook user: a one-line repr, the series written once, figures returned."""

from __future__ import annotations

import numpy as np

from uavrig.results import ARRAY_FIELDS, FINE_SERIES, SAMPLE_SERIES, RunResult, sample_log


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

    from uavrig import plots

    res = _result(201)
    for fn in (plots.plot_states, plots.plot_inputs):
        fig = fn(res, None)
        assert isinstance(fig, Figure)
        assert fn([res, res], tmp_path / f"{fn.__name__}.png") is not None
        assert (tmp_path / f"{fn.__name__}.png").stat().st_size > 10_000
