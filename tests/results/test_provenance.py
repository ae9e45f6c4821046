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
