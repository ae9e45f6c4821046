"""Fingerprints of runs: every input that decides a run changes it; nothing else does."""

from __future__ import annotations

import shutil
from pathlib import Path

from uavrig.results import provenance
from uavrig.results.provenance import canonical, controller_code
from uavrig.scenario.schema import Scenario, load_scenario
from uavrig.sim import run_fingerprint

TOY = (Path(__file__).parents[1] / "toy_controller.py")


def test_the_same_run_has_the_same_fingerprint():
    sc = load_scenario("scenario1")
    assert run_fingerprint(sc, "lqr") == run_fingerprint(load_scenario("scenario1"), "lqr")


def test_seed_preset_settings_and_params_change_it():
    sc = load_scenario("scenario1")
    base = run_fingerprint(sc, "lqr")
    changed = {
        run_fingerprint(sc.replace(seed=sc.seed + 1), "lqr"),
        run_fingerprint(sc.replace(params=sc.params.replace(m1=sc.params.m1 * 1.01)), "lqr"),
        run_fingerprint(sc, "lqr", preset="design1"),
        run_fingerprint(sc, "pole-placement"),
    }
    assert base not in changed and len(changed) == 4


def test_where_the_data_came_from_does_not_count_but_its_values_do():
    data = {"name": "mine", "duration": 1.0, "reference": {"steps": [{"t": 0.0, "x": 0.5, "y": 0.0}]}}
    a = Scenario(data, source="one.yaml")
    b = Scenario({**data, "seed": 0, "Ts": 0.05}, source="two.yaml")  # the defaults, written out
    c = a.replace(reference={"steps": [{"t": 0.0, "x": 0.4, "y": 0.0}]})
    assert run_fingerprint(a, "lqr") == run_fingerprint(b, "lqr")
    assert run_fingerprint(a, "lqr") != run_fingerprint(c, "lqr")  # same name, other reference


def test_a_plugin_file_edit_changes_it(tmp_path):
    plugin = tmp_path / "my_ctrl.py"
    shutil.copy(TOY, plugin)
    spec = f"{plugin}:TruthLQR"
    before = controller_code(spec)
    plugin.write_text(plugin.read_text() + "\n# tuned\n")
    after = controller_code(spec)
    assert before["files"] and before != after


def test_floats_are_kept_exactly():
    assert canonical(0.1) != canonical(0.1 + 2**-56)  # the next float after 0.1
    assert canonical(0.0) != canonical(-0.0)
    assert canonical({"b": 1, "a": 2}) == canonical({"a": 2, "b": 1})


def test_an_object_of_no_known_kind_matches_nothing():
    thing = object()
    assert canonical(thing) != canonical(thing)


def test_source_digest_is_computed_once():
    assert provenance.source_digest() is provenance.source_digest()


def test_code_digest_ignores_comments_docstrings_and_layout_but_not_code(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('"""A module."""\n\nX = 1\n\n\ndef g(a):\n    """Twice."""\n    return 2 * a\n')
    before = provenance.code_digest(f)
    f.write_text('"""A module, said otherwise."""\n# a comment\nX = 1  # one\n\ndef g(a):\n    return 2 * a\n')
    assert provenance.code_digest(f) == before
    f.write_text('"""A module."""\n\nX = 1\n\n\ndef g(a):\n    """Twice."""\n    return 3 * a\n')
    assert provenance.code_digest(f) != before


def test_a_run_is_fingerprinted_by_the_code_it_imports():
    files = provenance.source_files(provenance.RUN_MODULES + ("uavrig.controllers.lqr",))
    for needed in ("uavrig/sim.py", "uavrig/rig.py", "uavrig/model/plant.py", "controllers/lqr.py",
                   "controllers/_linear_law.py"):
        assert needed in files, needed
    for other in ("uavrig/sweep/report.py", "uavrig/cli/app.py", "controllers/nmpc.py", "uavrig/render/video.py"):
        assert other not in files, other  # a run imports none of these: a change there reruns nothing


def test_a_changed_file_is_named():
    old = {"uavrig/rig.py": "a" * 16, "uavrig/sim.py": "b" * 16, "/home/me/my_gains.py": "c" * 16}
    new = {**old, "uavrig/rig.py": "d" * 16, "/home/me/my_gains.py": "e" * 16}
    parts_old = {"uavrig_source": "1", "controller_code": "2", "scenario": "3"}
    parts_new = {"uavrig_source": "4", "controller_code": "5", "scenario": "3"}
    said = provenance.changed_parts(parts_old, parts_new, old_files=old, new_files=new)
    assert said == ["uavrig's code (uavrig/rig.py)", "controller's code (/home/me/my_gains.py)"]
