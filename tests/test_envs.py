"""The Gymnasium environments: the checker, seeding, the controller bridge both ways."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from uavrig import sim  # noqa: E402
from uavrig.envs import ControllerPolicy, PolicyController, register_envs  # noqa: E402
from uavrig.scenario import Scenario, load_scenario  # noqa: E402

register_envs()  # the entry point does it when uavrig is installed; here the tests may run from a checkout


def short(name: str = "scenario3", duration: float = 2.0) -> Scenario:
    sc = load_scenario(name)
    return Scenario.from_dict({**sc.raw, "duration": duration, "name": f"{name}-short"}, source=f"{name}, shortened")


NOISY = {"noise_std": {"x": 0.0005, "y": 0.0005, "theta": 0.002, "phi": 0.002}, "quantization": "encoders"}


@pytest.mark.parametrize("env_id", ["uavrig/Rig-v0", "uavrig/RigSwing-v0"])
@pytest.mark.parametrize("options", [{}, {"action": "thrust_torque"}, {"state_in_info": True},
                                     {"randomize": {"m1": {"uniform": [0.3, 0.6]}, "c_y": {"normal": [0.1, 0.01]}}},
                                     {"weights": {"swing": 2.0}, "terminate_on_limit": False}])
def test_check_env_passes(env_id, options):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, scenario=short("scenario3" if env_id.endswith("Rig-v0") else "swing", 1.0), **options)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_spaces_bounds_and_info():
    base = short()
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


def test_episode_truncates_at_the_duration_with_metrics():
    env = gym.make("uavrig/Rig-v0", scenario=short(duration=0.5))
    env.reset(seed=0)
    hover = env.unwrapped.input_to_action(env.unwrapped.rig.hover_input)
    steps, done = 0, False
    while not done:
        _, _, term, trunc, info = env.step(hover)
        steps += 1
        done = term or trunc
    assert trunc and not term and steps == 10
    assert info["metrics"]["samples"] == 10 and info["end_reason"] == "completed"


def test_seeds_reproduce_episodes():
    def episode(seed):
        env = gym.make("uavrig/RigSwing-v0", scenario=short("swing", 1.0),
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


def test_lqr_policy_reproduces_uavrig_sim_bit_for_bit():
    base = short("scenario3", 4.0)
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


def test_policy_controller_runs_in_uavrig_sim():
    hover_calls = []

    def hover_policy(obs):
        hover_calls.append(obs)
        return np.array([-0.27, -0.27])  # both propellers a little below their middle: roughly hover

    cls = PolicyController.wrap(hover_policy, name="hover")
    res = sim.run(short(duration=1.0), cls)
    assert res.complete and len(hover_calls) == len(res.t) == 20
    assert hover_calls[0].shape == (10,)
    np.testing.assert_allclose(res.u_cmd[0], [(1 - 0.27) * res.params.thrust_max, 0.0], atol=1e-12)
    with pytest.raises(TypeError):
        PolicyController.wrap("not callable")


def test_bad_options_are_refused():
    for kwargs, words in (({"action": "torque"}, "action"), ({"weights": {"speed": 1.0}}, "weights.speed"),
                          ({"weights": {"swing": -1}}, "weights.swing"),
                          ({"randomize": {"mass": {"uniform": [1, 2]}}}, "randomize.mass"),
                          ({"randomize": {"m1": {"gamma": [1, 2]}}}, "unknown distribution"),
                          ({"randomize": {"m1": {"uniform": [2, 1]}}}, "low <= high"),
                          ({"initial_phi": (0.5, 0.1)}, "initial_phi"),
                          ({"render_mode": "ascii"}, "render_mode")):
        with pytest.raises(ValueError, match=words):
            gym.make("uavrig/Rig-v0", scenario=short(), **kwargs)
