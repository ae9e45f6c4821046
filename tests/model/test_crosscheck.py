"""The model cross-check rows and their convergence."""

import json

import pytest

from uavrig.cli import main
from uavrig.model import crosscheck as check


def test_check_passes_at_the_defaults():
    report = check.run_check()
    assert report.passed
    assert report.jacobian_rel_err_A <= check.JACOBIAN_TOL and report.jacobian_rel_err_B <= check.JACOBIAN_TOL
    assert max(report.free_response_max_err.values()) <= check.FREE_RESPONSE_TOL
    assert report.linear_vs_nonlinear_rel_err <= check.LINEAR_REL_TOL


def test_free_response_error_shrinks_with_the_step():
    # RK4 is 4th order: halving the step divides the error by ~16; steps large enough that the
    # error stays well above the reference solution's own accuracy (rtol 1e-10)
    coarse = check.free_response_error(timestep=0.01)
    fine = check.free_response_error(timestep=0.005)
    for axis in coarse:
        assert fine[axis] < coarse[axis] / 8
    # Euler is 1st order: halving the step halves the error
    e1 = check.free_response_error(timestep=0.001, integrator="Euler")
    e2 = check.free_response_error(timestep=0.0005, integrator="Euler")
    for axis in e1:
        assert e2[axis] == pytest.approx(e1[axis] / 2, rel=0.1)


def test_check_fails_when_the_models_disagree(monkeypatch):
    """The check can fail: an analytic model with a wrong c_theta is caught by row (a)."""
    from uavrig.params import Params

    real = check.analytic_jacobians

    def wrong(p, *a, **k):
        return real(p.replace(c_theta=2 * p.c_theta), *a, **k)

    monkeypatch.setattr(check, "analytic_jacobians", wrong)
    report = check.run_check(Params())
    assert not report.passed
    assert report.jacobian_rel_err_A > check.JACOBIAN_TOL


def test_check_json_keys(capsys):
    assert main(["check", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("jacobian_rel_err_A", "jacobian_rel_err_B", "free_response_max_err",
                "linear_vs_nonlinear_rel_err", "passed"):
        assert key in out
    assert set(out["free_response_max_err"]) == {"x", "y", "theta", "phi"}
    assert out["passed"] is True
