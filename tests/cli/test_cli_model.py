"""uavrig analyze / sim-free / export-model / bad input."""

import json

import mujoco
import numpy as np

from uavrig.cli import main


def test_analyze_json(capsys, tmp_path):
    plot = tmp_path / "poles.png"
    assert main(["analyze", "--json", "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("A_c", "B_c", "C_c", "A_d", "B_d", "eig_c", "eig_d", "schur", "reachability_rank",
                "observability_rank", "Ts"):
        assert key in out
    assert np.array(out["A_c"]).shape == (8, 8) and np.array(out["B_d"]).shape == (8, 2)
    assert out["reachability_rank"] == 8 and out["observability_rank"] == 8
    # x and y are free integrators: two discrete poles on the unit circle, so A_d is not Schur
    assert out["schur"] is False
    assert sum(abs(complex(*z)) > 1 - 1e-9 for z in out["eig_d"]) == 2
    assert out["Ts"] == 0.05
    assert plot.stat().st_size > 10_000


def test_analyze_text(capsys):
    assert main(["analyze", "--source", "analytic"]) == 0
    text = capsys.readouterr().out
    assert "A_c =" in text and "reachability rank 8/8" in text


def test_sim_free_writes_the_figure(tmp_path, capsys):
    out = tmp_path / "free.png"
    assert main(["sim-free", "--plot", str(out), "--duration", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert out.stat().st_size > 10_000
    assert data["limit_hit"] is False and len(data["final_state"]) == 8


def test_export_model_compiles_again(tmp_path):
    out = tmp_path / "rig.xml"
    assert main(["export-model", str(out), "--set", "m1=0.5"]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.body("pendulum").mass[0] == 0.5


def test_bad_parameter_input_is_refused(tmp_path, capsys):
    assert main(["check", "--set", "m1=-1"]) == 2
    assert "'m1'" in capsys.readouterr().err
    bad = tmp_path / "p.yaml"
    bad.write_text("mass: 3\n")
    assert main(["analyze", "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "unknown key 'mass'" in err


def test_analyze_controller_poles(capsys, tmp_path):
    plot = tmp_path / "cl.png"
    assert main(["analyze", "--ctrl", "pole-placement", "--preset", "poles1", "--json", "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["controller"] == "pole-placement / poles1"
    cl = sorted(complex(*z).real for z in out["poles"]["closed loop"])
    # the thesis's p_CL1 real parts (eq. 38), placed to 1e-6
    np.testing.assert_allclose(cl, sorted([0.6, 0.61, 0.9, 0.9, 0.9, 0.91, 0.7, 0.7, 0.0, 0.0]), atol=1e-6)
    assert len(out["poles"]["observer"]) == 8
    assert plot.stat().st_size > 10_000


def test_analyze_controller_errors(capsys):
    assert main(["analyze", "--ctrl", "nmpc"]) == 2
    assert "no linear closed loop" in capsys.readouterr().err
    assert main(["analyze", "--ctrl", "lqr", "--preset", "nope"]) == 2
    assert "presets: design1" in capsys.readouterr().err
    assert main(["analyze", "--preset", "poles1"]) == 2


def test_bad_physics_options(capsys):
    assert main(["check", "--integrator", "Verlet"]) == 2
    assert "RK4" in capsys.readouterr().err
    assert main(["sim-free", "--timestep", "0"]) == 2


def test_building_the_parser_imports_no_mujoco():
    import subprocess
    import sys

    code = "import sys; from uavrig.cli.app import build_parser; build_parser(); print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
