"""The MuJoCo plant: built from Params, mixer and clipping, limits, warnings, coordinates."""

import mujoco
import numpy as np
import pytest

from uavrig.model.plant import Plant, build_model
from uavrig.params import Params
from uavrig.resources import rig_path, scene_path


def test_model_files_found():
    assert rig_path().is_file() and scene_path().is_file()


def test_parameters_reach_the_compiled_model(params):
    m = build_model(params)
    body = {n: m.body(n) for n in ("guide", "trolley", "quadrotor", "pendulum")}
    assert body["guide"].mass[0] == params.m4
    assert body["trolley"].mass[0] == params.m3
    assert body["quadrotor"].mass[0] == params.m2
    assert body["pendulum"].mass[0] == params.m1
    assert body["quadrotor"].ipos[2] == pytest.approx(-params.a2)
    assert body["pendulum"].pos[2] == pytest.approx(-params.a3)
    assert body["pendulum"].ipos[2] == pytest.approx(-params.l)
    assert body["quadrotor"].inertia[1] == params.I_S2
    assert body["pendulum"].inertia[1] == params.I_S1
    np.testing.assert_array_equal(m.dof_damping, [params.c_x, params.c_y, params.c_theta, params.c_phi])
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[0, params.thrust_max]] * 2)
    assert m.site("thrust_right").pos[0] == pytest.approx(params.a1)
    np.testing.assert_array_equal(m.jnt_range[:2], [[-1, 1], [-1, 1]])


def test_absolute_convention_moves_damping_to_tendon():
    m = build_model(Params(phi_damping="absolute"))
    assert m.dof_damping[3] == 0.0 and m.tendon_damping[0] == Params().c_phi


def test_heavier_load_changes_the_plant():
    m = build_model(Params(m1=0.6))
    assert m.body("pendulum").mass[0] == 0.6


def test_plant_state_and_sensors(rng, params):
    plant = Plant(params)
    x = np.array([0.1, -0.2, 0.3, -0.4, 0.5, 0.6, 0.7, 0.8])
    plant.set_state(x)
    # through MuJoCo's relative hinge and its sensors: one subtraction and one addition, round-off only
    np.testing.assert_allclose(plant.state(), x, atol=1e-14)
    np.testing.assert_allclose(plant.measure(), x[:4], atol=1e-14)


def test_motor_clipping_is_counted(params):
    plant = Plant(params)
    applied = plant.apply(np.array([50.0, 0.0]))
    assert plant.events.motor_clips == 1
    np.testing.assert_allclose(plant.motors, [params.thrust_max] * 2)
    assert applied[0] == pytest.approx(2 * params.thrust_max)
    plant.apply(np.array([-5.0, 0.0]))
    assert plant.events.motor_clips == 2 and np.all(plant.motors == 0)
    plant.apply(np.array(params.u_hover))
    assert plant.events.motor_clips == 2


def test_hover_is_an_equilibrium(params):
    plant = Plant(params)
    plant.step(2000)
    # RK4 at 1 ms holds the exact equilibrium to round-off
    np.testing.assert_allclose(plant.state(), 0.0, atol=1e-12)


def test_travel_limit_is_reported(params):
    plant = Plant(params)
    plant.apply(np.array([2 * params.thrust_max, 0.0]))  # full thrust: climbs into the top stop
    plant.step(3000)
    ev = plant.events
    assert "y" in ev.limit_joints and ev.limit_steps > 0 and ev.first_limit_time is not None
    assert plant.state()[1] == pytest.approx(params.travel, abs=0.02)  # held by the stop (soft constraint)


def test_random_controls_give_no_mujoco_warning(rng, params):
    m = build_model(params)
    d = mujoco.MjData(m)
    for _ in range(5000):  # 5 s at 1 ms
        if d.time % 0.05 < m.opt.timestep:
            d.ctrl[:] = rng.uniform(0.0, params.thrust_max, size=2)
        mujoco.mj_step(m, d)
    assert all(int(w.number) == 0 for w in d.warning), [int(w.number) for w in d.warning]
    assert np.all(np.isfinite(d.qpos))


def test_clip_motors_is_the_numpy_mix_and_clip_rule_bit_for_bit():
    """The scalar mixer-and-clip equals np.clip on the mixed motors and the mixer matrix product exactly
    (tolerance 0: every run's pinned hash depends on these bits), NaN and infinities included."""
    from uavrig import coords

    def reference(u, a1, tmax):
        motors = coords.motors_from_input(u, a1)
        clipped = np.clip(motors, 0.0, tmax)
        return clipped, coords.input_from_motors(clipped, a1), bool(np.any(clipped != motors))

    rng = np.random.default_rng(3)
    cases = [np.array(c, dtype=float) for c in
             ([np.nan, 0.0], [np.inf, 0.0], [-np.inf, 1.0], [0.0, 0.0], [-0.0, -0.0], [1e-300, 0.0])]
    cases += list(rng.normal(size=(3000, 2)) * [15.0, 3.0] + [18.0, 0.0])
    for a1, tmax in ((0.2, 12.0), (0.1575, 12.66)):
        for u in cases:
            got, want = coords.clip_motors(u, a1, tmax), reference(u, a1, tmax)
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
            assert np.array_equal(np.signbit(got[1]), np.signbit(want[1]))
            assert got[2] == want[2]
