"""The Gymnasium environments: the checker, seeding, the controller bridge both ways."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from uavrig import sim  # noqa: E402
from uavrig.envs import ControllerPolicy, PolicyController, register_envs  # noqa: E402
from uavrig.scenario.schema import Scenario  # noqa: E402

register_envs()  # importing uavrig.envs did it already; calling it again is harmless


NOISY = {"noise_std": {"x": 0.0005, "y": 0.0005, "theta": 0.002, "phi": 0.002}, "quantization": "encoders"}


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # [T, M] in N and N m, by design
@pytest.mark.parametrize("env_id", ["uavrig/Rig-v0", "uavrig/RigSwing-v0"])
@pytest.mark.parametrize("options", [{}, {"action": "thrust_torque"}, {"state_in_info": True},
                                     {"randomize": {"m1": {"uniform": [0.3, 0.6]}, "c_y": {"normal": [0.1, 0.01]}}},
                                     {"weights": {"swing": 2.0}, "terminate_on_limit": False}])
def test_check_env_passes(env_id, options, short_scenario):
    from gymnasium.utils.env_checker import check_env

    name = "scenario3" if env_id.endswith("Rig-v0") else "swing"
    env = gym.make(env_id, scenario=short_scenario(name, 1.0), **options)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_spaces_bounds_and_info(short_scenario):
    base = short_scenario()
    env = gym.make("uavrig/Rig-v0", scenario=Scenario.from_dict({**base.raw, "sensors": NOISY}, source="noisy"),
                   state_in_info=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and np.all(np.isfinite(env.observation_space.high))
    assert obs.shape == (10,) and "state" in info and info["state"].shape == (8,)
    obs2, r, term, trunc, info = env.step(env.action_space.sample())
    assert set(info["reward_terms"]) == {"tracking", "swing", "effort", "action_rate", "travel"}
    assert r == pytest.approx(sum(info["reward_terms"].values()))
    # the observation holds the measured outputs (noisy here), not the true state of info["state"]
    assert not np.array_equal(obs2[:4], info["state"][:4])
    np.testing.assert_allclose(obs2[:4], info["state"][:4], atol=0.02)
    env.close()


def test_episode_truncates_at_the_duration_with_metrics(short_scenario):
    env = gym.make("uavrig/Rig-v0", scenario=short_scenario(duration=0.5))
    env.reset(seed=0)
    hover = env.unwrapped.input_to_action(env.unwrapped.rig.hover_input)
    steps, done = 0, False
    while not done:
        _, _, term, trunc, info = env.step(hover)
        steps += 1
        done = term or trunc
    assert trunc and not term and steps == 10
    assert info["metrics"]["samples"] == 10 and info["end_reason"] == "completed"
    # docs/envs.md: the keys of `uavrig sim --json` (but out, final_error_mm), labelled as said there
    m = info["metrics"]
    assert (m["controller"], m["preset"]) == ("gymnasium policy", "")
    reference = sim.run(short_scenario(duration=0.5), "lqr").metrics
    assert set(m) == set(reference), set(m) ^ set(reference)


def test_seeds_reproduce_episodes(short_scenario):
    def episode(seed):
        env = gym.make("uavrig/RigSwing-v0", scenario=short_scenario("swing", 1.0),
                       randomize={"m1": {"uniform": [0.3, 0.6]}})
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(10):
            out.append(env.step(env.action_space.sample())[0])
        return np.array(out), env.unwrapped.scenario

    a, sa = episode(7)
    b, sb = episode(7)
    c, sc = episode(8)
    np.testing.assert_array_equal(a, b)
    assert sa.params.m1 == sb.params.m1 != sc.params.m1 and sa.x0[3] == sb.x0[3] != sc.x0[3]
    assert not np.array_equal(a, c)


def test_an_episode_saves_its_own_scenario(short_scenario):
    env = gym.make("uavrig/RigSwing-v0", scenario=short_scenario("swing", 0.2),
                   randomize={"m1": {"uniform": [0.3, 0.6]}}, initial_phi=(0.1, 0.2))
    env.reset(seed=4)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.unwrapped.input_to_action(env.unwrapped.rig.hover_input))
        done = term or trunc
    sc, data = env.unwrapped.scenario, env.unwrapped.result.meta["scenario_data"]
    assert data["seed"] == sc.seed == 4 and data["params"]["m1"] == sc.params.m1 != short_scenario("swing").params.m1
    assert data["initial_state"][3] == sc.x0[3] and 0.1 <= sc.x0[3] <= 0.2
    assert Scenario.from_dict(data, source=sc.source) == sc  # the saved data rebuilds the episode's scenario
    env.close()


def test_lqr_policy_reproduces_uavrig_sim_bit_for_bit(short_scenario):
    base = short_scenario("scenario3", 4.0)
    sc = Scenario.from_dict({**base.raw, "sensors": NOISY, "seed": 5}, source="noisy")
    ref = sim.run(sc, "lqr")
    env = gym.make("uavrig/Rig-v0", scenario=sc, action="thrust_torque")
    policy = ControllerPolicy("lqr", env)
    obs, _ = env.reset(seed=5)
    policy.reset()
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs))
        done = term or trunc
    res = env.unwrapped.result
    for key in ("x", "y", "u_cmd", "u_applied", "motors", "x_fine", "reference"):
        np.testing.assert_array_equal(getattr(res, key), getattr(ref, key), err_msg=key)
    skip = {"compute_time_ms", "controller", "preset"}
    assert {k: v for k, v in res.metrics.items() if k not in skip} == {
        k: v for k, v in ref.metrics.items() if k not in skip}


def test_policy_controller_runs_in_uavrig_sim(short_scenario):
    hover_calls = []

    def hover_policy(obs):
        hover_calls.append(obs)
        return np.array([-0.27, -0.27])  # both propellers a little below their middle: roughly hover

    cls = PolicyController.wrap(hover_policy, name="hover")
    res = sim.run(short_scenario(duration=1.0), cls)
    assert res.complete and len(hover_calls) == len(res.t) == 20
    assert hover_calls[0].shape == (10,)
    np.testing.assert_allclose(res.u_cmd[0], [(1 - 0.27) * res.params.thrust_max, 0.0], atol=1e-12)
    with pytest.raises(TypeError):
        PolicyController.wrap("not callable")


def test_bad_options_are_refused(short_scenario):
    for kwargs, words in (({"action": "torque"}, "action"), ({"weights": {"speed": 1.0}}, "weights.speed"),
                          ({"weights": {"swing": -1}}, "weights.swing"),
                          ({"randomize": {"mass": {"uniform": [1, 2]}}}, "randomize.mass"),
                          ({"randomize": {"m1": {"gamma": [1, 2]}}}, "unknown distribution"),
                          ({"randomize": {"m1": {"uniform": [2, 1]}}}, "low <= high"),
                          ({"randomize": {"m1": {"uniform": [-1, 0]}}}, "randomize.m1: -1"),
                          ({"initial_phi": (0.5, 0.1)}, "initial_phi"),
                          ({"render_size": (100000, 480)}, "render_size")):
        with pytest.raises(ValueError, match=words):
            gym.make("uavrig/Rig-v0", scenario=short_scenario(), **kwargs)
    # Gymnasium itself warns about an unknown render mode before the environment refuses it
    with pytest.warns(UserWarning, match="render_mode='ascii'"), pytest.raises(ValueError, match="render_mode"):
        gym.make("uavrig/Rig-v0", scenario=short_scenario(), render_mode="ascii")


@pytest.mark.slow  # a fresh interpreter importing Gymnasium, MuJoCo and the rig: 3-20 s on a shared machine
def test_gymnasium_make_needs_no_uavrig_import():
    import subprocess
    import sys

    # Gymnasium imports the module named before the colon; the user's code imports only gymnasium
    code = ("import sys, gymnasium\n"
            "env = gymnasium.make('uavrig.envs:uavrig/Rig-v0')\n"
            "obs, _ = env.reset(seed=0)\n"
            "print(type(env.unwrapped).__module__, obs.shape)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["uavrig.envs.rig_env", "(10,)"]


def test_make_vec_async_runs_two_workers(short_scenario):
    venv = gym.make_vec("uavrig/Rig-v0", num_envs=2, vectorization_mode="async", scenario=short_scenario(duration=0.5))
    try:
        obs, _ = venv.reset(seed=1)
        assert obs.shape == (2, 10)
        for _ in range(12):  # past the end of the 10-sample episodes: autoreset
            obs, rew, term, trunc, _ = venv.step(np.zeros((2, 2)))
        assert obs.shape == (2, 10) and rew.shape == (2,)
    finally:
        venv.close()


@pytest.mark.slow  # a GL context, or the render worker process when this process has none: 2-10 s
@pytest.mark.filterwarnings("ignore::UserWarning")  # GLFW's complaint when it is not the backend
def test_rgb_array_render(short_scenario):
    env = gym.make("uavrig/Rig-v0", scenario=short_scenario(duration=0.5), render_mode="rgb_array",
                   render_size=(160, 120))
    env.reset(seed=0)
    frame = env.render()
    env.step(np.zeros(2))
    frame2 = env.render()
    env.close()
    assert frame.shape == frame2.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a picture of the rig, not a blank frame


def test_the_docs_example_runs(capsys):
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "envs.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]  # the random and LQR policies
    exec(compile(block, "docs/envs.md", "exec"), {})  # noqa: S102 - the documentation's own example
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("random: ") and out[1].startswith("lqr: completed ")
