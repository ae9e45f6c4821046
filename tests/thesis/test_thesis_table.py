"""``uavrig thesis``: the rows, the done-means numbers of scenario 3, and the command's input checks."""

from __future__ import annotations

import json

import pytest

from uavrig import sim
from uavrig.cli.app import main
from uavrig.thesis import config, table


@pytest.fixture(scope="module")
def scenario3_runs() -> dict:
    runs = {}
    for ctrl, preset in (("lqr", "design2"), ("pole-placement", "poles1")):
        runs[(ctrl, preset, "scenario3")] = sim.run(config.scenario("scenario3"), ctrl, preset=preset,
                                                    overrides=config.THESIS_LOOP)
    return runs


def test_scenario3_peaks_as_the_thesis_reports(scenario3_runs: dict) -> None:
    """sec. 2.11: LQR design2 T = 50 N (within 5 %), M = 1 N m (within 10 %); pole set 1 T = 42 N, M = 0.5 N m
    (within 15 %: MATLAB's place() chose other eigenvectors than SciPy's, docs/thesis.md)."""
    lqr = scenario3_runs[("lqr", "design2", "scenario3")].metrics
    pp = scenario3_runs[("pole-placement", "poles1", "scenario3")].metrics
    assert lqr["peak_T"] == pytest.approx(50.0, rel=0.05)
    assert lqr["peak_abs_M"] == pytest.approx(1.0, rel=0.10)
    assert pp["peak_T"] == pytest.approx(42.0, rel=0.15)
    assert pp["peak_abs_M"] == pytest.approx(0.5, rel=0.15)


def test_the_loop_is_the_thesis_loop(scenario3_runs: dict) -> None:
    """No hover feed-forward: the first command is 0 (x_hat = 0, x_I = 0), and y drops before it rises."""
    r = scenario3_runs[("lqr", "design2", "scenario3")]
    assert list(r.u_cmd[0]) == [0.0, 0.0]
    assert r.x[:, 1].min() < -0.01
    assert list(r.meta["params"]["errata"]) == ["appA-G14", "appA-Q3", "appA-Q4"]


def test_rows_have_the_promised_keys_and_statuses() -> None:
    rows = table.appendix_b_rows("thesis") + table.model_rows("thesis") + table.pole_rows("thesis")
    for r in rows:
        assert tuple(r) == table.ROW_KEYS and r["status"] in table.STATUSES and r["reason"]
    assert sum(r["quantity"].startswith(("A_", "B_")) for r in rows) == 160
    assert all(r["status"] == "matches" for r in rows if r["quantity"].startswith(("A_", "B_")))
    correct = table.appendix_b_rows("correct")
    assert sum(r["status"] == "differs" for r in correct) > 10  # the errata's entries


@pytest.mark.parametrize("argv, text", [
    (["thesis", "--model", "nope"], "--model"),
    (["thesis", "--plots", "/proc/no/such"], "/proc/no/such"),
])
def test_bad_input_is_one_line_exit_2(argv: list[str], text: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and text in err


@pytest.mark.slow
def test_json_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["thesis", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data) == ["rows"]
    rows = data["rows"]
    assert all(list(r) == list(table.ROW_KEYS) and r["status"] in table.STATUSES and r["reason"] for r in rows)
    peak = {(r["quantity"], r["controller"], r["preset"], r["scenario"]): r for r in rows}
    assert peak[("peak_T", "lqr", "design2", "scenario3")]["status"] == "within"
    assert peak[("peak_abs_M", "pole-placement", "poles1", "scenario3")]["status"] == "within"
