"""The real rig's models in the closed loop: identity at the defaults, a delay's shift, the supervisor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavrig import coords
from uavrig.params import Params
from uavrig.realism.actuators import EscChainSettings, eq18
from uavrig.realism.measurement import EncoderModel
from uavrig.realism.rig import CommandDelay, RealRig, make_rig
from uavrig.realism.settings import Realism
from uavrig.realism.supervisor import Supervisor, SupervisorSettings
from uavrig.rig import Rig


def commands(n: int) -> np.ndarray:
    """An open-loop command sequence: hover, then a thrust and torque wobble from sample 3 on."""
    T_e = Params().hover_thrust
    k = np.arange(n)
    on = k >= 3
    return np.stack([T_e + on * 2.0 * np.sin(0.7 * k), on * 0.05 * np.cos(0.4 * k)], axis=1)


def drive(rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    ys = [rig.measurement]
    for u in commands(rig.n_steps):
        out = rig.advance(u)
        if out.done:
            break
        ys.append(rig.measurement)
    r = rig.result()
    return np.array(ys), r.x_fine


def test_default_realism_is_a_plain_rig_and_changes_nothing(short_scenario):
    sc = short_scenario(None, 1.0)
    assert type(make_rig(sc)) is Rig
    y0, x0 = drive(Rig(sc))
    y1, x1 = drive(RealRig(sc, Realism()))
    np.testing.assert_array_equal(y0, y1)  # bit for bit
    np.testing.assert_array_equal(x0, x1)
    assert type(make_rig(sc)) is Rig and Realism().is_default


def test_command_delay_shifts_the_response(short_scenario):
    """From rest at hover, a delay of two fine-log intervals shifts the whole response by two entries.

    Tolerance 1e-12: at rest under hover thrust the plant is at equilibrium only to round-off, so the
    two runs are the same computation up to that.
    """
    sc = short_scenario(None, 1.0)
    _, x_plain = drive(Rig(sc))
    rig = RealRig(sc, Realism(command_delay=0.02))
    assert rig.command_delay_s == pytest.approx(0.02)
    _, x_late = drive(rig)
    np.testing.assert_allclose(x_late[2:], x_plain[:-2], atol=1e-12)
    np.testing.assert_allclose(x_late[:2], x_plain[:1].repeat(2, axis=0), atol=1e-12)


def test_command_delay_plan_carries_over_samples():
    d = CommandDelay(steps=70, substeps=50)  # 1.4 samples
    d.reset(np.zeros(2))
    one, two = np.ones(2), 2 * np.ones(2)
    assert [off for off, _ in d.plan(0, one)] == [0]  # nothing arrives in sample 0
    p1 = d.plan(1, two)
    assert [off for off, _ in p1] == [0, 20] and np.array_equal(p1[1][1], one)  # sample 0's command at 70
    p2 = d.plan(2, 3 * np.ones(2))
    assert [off for off, _ in p2] == [0, 20] and np.array_equal(p2[0][1], one) and np.array_equal(p2[1][1], two)


def test_measurement_delay_shifts_the_measurement(short_scenario):
    sc = short_scenario(None, 1.0)
    y_plain, x_plain = drive(Rig(sc))
    y_late, x_late = drive(RealRig(sc, Realism(measurement_delay=0.1)))  # 2 samples
    np.testing.assert_array_equal(x_late, x_plain)  # an open-loop run: the plant does not see it
    np.testing.assert_array_equal(y_late[2:], y_plain[:-2])
    np.testing.assert_array_equal(y_late[:2], y_plain[:1].repeat(2, axis=0))


def test_eq18_map_in_the_loop_gives_what_the_map_gives(short_scenario):
    sc = short_scenario(None, 1.0, params={"thrust_max": float(eq18().peak_thrust)})
    rig = RealRig(sc, Realism(thrust_map="eq18", esc=EscChainSettings(thrust_scale=0.95)))
    rig.advance(np.array([20.0, 0.1]))
    demand = coords.motors_from_input(np.array([20.0, 0.1]), sc.params.a1)
    r = rig.result()
    np.testing.assert_allclose(r.motors[0], 0.95 * demand, rtol=1e-9)  # inverse then map: x 0.95 only
    assert r.meta["realism"]["thrust_map"] == "eq18"


def test_dropout_and_encoders_are_counted_and_seeded(short_scenario):
    sc = short_scenario(None, 2.0, seed=4)
    rz = Realism(dropout=0.3, encoders=EncoderModel(absolute_angles=True, mount_angle=(1.0, 2.0)))
    y1, _ = drive(RealRig(sc, rz))
    rig = RealRig(sc, rz)
    y2, _ = drive(rig)
    np.testing.assert_array_equal(y1, y2)  # same seed, same run
    r = rig.result()
    assert r.metrics["sensor_dropouts"] == r.meta["realism"]["sensor_dropouts"] > 0
    held = np.all(y2[1:] == y2[:-1], axis=1)
    assert held.sum() >= r.metrics["sensor_dropouts"]  # every loss holds the previous reading


def test_min_travel_margin_metric(short_scenario):
    r = Rig(short_scenario(None, 1.0)).result()
    travel = r.params.travel
    assert r.metrics["min_travel_margin"] == pytest.approx(travel - np.max(np.abs(r.x_fine[:, :2])))
    assert r.metrics["safety_trips"] == 0 and r.metrics["sensor_dropouts"] == 0 and r.metrics["command_delay_s"] == 0


# --- the supervisor ------------------------------------------------------------------------------------

def sup(**kw) -> Supervisor:
    return Supervisor(SupervisorSettings(enabled=True, **kw), travel=1.0, hover_thrust=20.0, Ts=0.05)


def test_supervisor_trips_on_the_predicted_travel_and_latches():
    s = sup(horizon=0.3, travel_margin=0.05)
    u = np.array([25.0, 0.2])
    assert np.array_equal(s.filter(0.0, np.array([0.80, 0, 0, 0]), u), u)
    # 0.80 -> 0.84 m in one sample is 0.8 m/s: 0.84 + 0.24 = 1.08 m predicted, beyond 0.95
    out = s.filter(0.05, np.array([0.84, 0, 0.1, 0]), u)
    assert s.tripped and len(s.trips) == 1 and s.trips[0].t == 0.05 and "x predicted" in s.trips[0].reason
    # level: hover thrust; PD on theta towards the braking tilt 0.3 rad s/m * 0.8 m/s = 0.24 rad
    np.testing.assert_allclose(out, [20.0, -1.0 * (0.1 - 0.24) - 0.15 * 0.1 / 0.05])
    out = s.filter(0.10, np.array([0.0, 0, 0, 0]), u)  # back in range: it stays tripped (latched)
    assert s.tripped and len(s.trips) == 1 and not np.array_equal(out, u)


def test_supervisor_trips_on_angle_and_rate_and_cuts():
    s = sup(action="cut")
    s.filter(0.0, np.zeros(4), np.ones(2))
    assert np.array_equal(s.filter(0.05, np.array([0, 0, math.pi / 4 + 0.01, 0]), np.ones(2)), np.zeros(2))
    assert "theta" in s.trips[0].reason
    r = sup(rate_max=(2.0, 2.0, 1.0, 1.0))
    r.filter(0.0, np.zeros(4), np.ones(2))
    r.filter(0.05, np.array([0, 0, 0, 0.06]), np.ones(2))  # phid 1.2 rad/s
    assert r.tripped and "phid" in r.trips[0].reason


def test_supervisor_in_the_loop_reports_trips(short_scenario):
    sc = short_scenario(None, 2.0)
    rig = RealRig(sc, Realism(safety=SupervisorSettings(enabled=True, angle_max=0.05)))
    for _ in range(40):  # a torque that tips the quadrotor beyond 0.05 rad
        if rig.advance(np.array([19.8, 0.3])).done:
            break
    r = rig.result()
    assert r.metrics["safety_trips"] == 1
    assert r.meta["realism"]["trips"][0]["reason"].startswith("|theta|")
    trip_k = int(round(r.meta["realism"]["trips"][0]["t"] / sc.Ts))
    assert abs(r.y[trip_k, 2]) > 0.05 >= abs(r.y[trip_k - 1, 2])


def test_level_action_keeps_the_torque_inside_the_motors():
    s = Supervisor(SupervisorSettings(enabled=True), travel=1.0, hover_thrust=20.0, Ts=0.05, a1=0.2, thrust_max=11.0)
    T, M = s.safe_action(np.array([0.0, 0.0, 0.5, 0.0]), np.array([0.0, -0.5, 5.0, 0.0]))
    motors = coords.motors_from_input(np.array([T, M]), 0.2)
    assert np.all(motors >= -1e-12) and np.all(motors <= 11.0 + 1e-12)  # no motor clipped: the torque is kept
    assert M == pytest.approx(-1.0 * 0.5 - 0.15 * 5.0)


def test_make_plant_and_the_environment_use_the_lab_models():
    from uavrig.rig import make_plant
    from uavrig.scenario.schema import load_scenario

    sc = load_scenario("lab")
    plant = make_plant(sc)
    assert plant.model.na == 2  # the motor lag's two activations
    assert isinstance(make_rig(sc, plant), RealRig)
    with pytest.raises(ValueError, match="motor lag"):
        make_rig(sc, make_plant("scenario3"))
    pytest.importorskip("gymnasium")
    from uavrig.envs.rig_env import RigEnv

    env = RigEnv("lab")
    env.reset(seed=0)
    assert isinstance(env.rig, RealRig)  # the environment runs the real rig's models too


def test_one_plant_builder_and_one_rig_builder():
    from uavrig.rig import make_plant
    from uavrig.scenario.schema import load_scenario

    lab, s3 = load_scenario("lab"), load_scenario("scenario3")
    assert Rig(lab).plant.model.na == 2 and make_plant(s3).model.na == 0  # the motor lag wherever a plant is built
    assert make_plant(lab, motor_tau=0.0).model.na == 0
    class Marked:
        """A mixin, as the HIL link's realtime arrivals are one."""

    link = make_rig(lab, mixin=Marked)  # make_rig's choice of rig, with the mixin before it
    assert isinstance(link, RealRig) and isinstance(link, Marked) and type(link) is type(make_rig(lab, mixin=Marked))
    assert type(make_rig(s3, mixin=Marked)).__mro__[1:3] == (Marked, Rig)
