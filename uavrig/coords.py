"""The one place where MuJoCo's coordinates meet the thesis's state, and where inputs meet motors.

Thesis state (public everywhere in uavrig), shape (8,):
    x = [x, y, theta, phi, xd, yd, thetad, phid]   (phi absolute, from the vertical)
MuJoCo generalized coordinates (hinges are relative), shapes (4,) and (4,):
    qpos = [x, y, theta, phi - theta],  qvel = [xd, yd, thetad, phid - thetad]
Input u = [T, M] (total thrust [N], torque [N m]); motors = [T_l, T_r] [N], with
    T = T_l + T_r,  M = a1 (T_r - T_l).
"""

from __future__ import annotations

import functools

import numpy as np

NX = 8
NU = 2
NY = 4
STATE_NAMES: tuple[str, ...] = ("x", "y", "theta", "phi", "xd", "yd", "thetad", "phid")
INPUT_NAMES: tuple[str, ...] = ("T", "M")
OUTPUT_NAMES: tuple[str, ...] = STATE_NAMES[:4]
STATE_UNITS: tuple[str, ...] = ("m", "m", "rad", "rad", "m/s", "m/s", "rad/s", "rad/s")

#: The rig's state bounds of thesis eq. 64: |x_i| <= STATE_BOUNDS[i] (the NMPC's constraints, the metrics' check).
STATE_BOUNDS: tuple[float, ...] = (1.0, 1.0, np.pi / 4, np.pi / 4, 2.0, 2.0, np.pi / 2, np.pi / 2)

# z = [qpos; qvel] (MuJoCo) -> x (thesis) is linear: x = S z, z = S^-1 x.
_S4 = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]], dtype=float)
MJ_TO_STATE: np.ndarray = np.block([[_S4, np.zeros((4, 4))], [np.zeros((4, 4)), _S4]])
STATE_TO_MJ: np.ndarray = np.linalg.inv(MJ_TO_STATE)


def state_from_mujoco(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Thesis state (8,) from MuJoCo qpos (4,) and qvel (4,)."""
    return MJ_TO_STATE @ np.concatenate([qpos, qvel])


def mujoco_from_state(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo (qpos (4,), qvel (4,)) from the thesis state (8,)."""
    z = STATE_TO_MJ @ np.asarray(x, dtype=float)
    return z[:4].copy(), z[4:].copy()


def outputs_from_sensors(sensordata: np.ndarray) -> np.ndarray:
    """Measured outputs y = [x, y, theta, phi] (4,) from the rig's jointpos sensors (x, y, theta, phi_rel)."""
    s = np.asarray(sensordata, dtype=float)
    return np.array([s[0], s[1], s[2], s[2] + s[3]])


def mixer_matrix(a1: float) -> np.ndarray:
    """Matrix G (2, 2) with [T, M] = G [T_l, T_r]."""
    return np.array([[1.0, 1.0], [-a1, a1]])


def motors_from_input(u: np.ndarray, a1: float) -> np.ndarray:
    """Motor thrusts [T_l, T_r] (2,) that give u = [T, M] (no clipping)."""
    T, M = float(u[0]), float(u[1])
    return np.array([0.5 * (T - M / a1), 0.5 * (T + M / a1)])


def input_from_motors(motors: np.ndarray, a1: float) -> np.ndarray:
    """U = [T, M] (2,) given by motor thrusts [T_l, T_r]."""
    return mixer_matrix(a1) @ np.asarray(motors, dtype=float)


@functools.lru_cache(maxsize=32)
def _mixer_readonly(a1: float) -> np.ndarray:
    """:func:`mixer_matrix` made once per arm length (read-only: it is shared)."""
    g = mixer_matrix(a1)
    g.flags.writeable = False
    return g


def clip_motors(u: np.ndarray, a1: float, thrust_max: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """What the motors do with the command u = [T, M] (2,): the one mixer-and-clip rule.

    Returns:
        (motor thrusts clipped to 0..thrust_max (2,), the input [T, M] they give (2,), whether a motor
        command was outside its range).

    It runs twice per sample (in the controller and at the plant), so it works on Python floats; the
    result is bit for bit that of ``np.clip(motors_from_input(u, a1), 0, thrust_max)`` and
    ``input_from_motors`` (the same products, the same matrix product for [T, M]; NaN stays NaN and
    counts as clipped, as ``np.clip`` and ``!=`` have it).
    """
    T, M = float(u[0]), float(u[1])
    left, right = 0.5 * (T - M / a1), 0.5 * (T + M / a1)
    lc = 0.0 if left < 0.0 else (thrust_max if left > thrust_max else left)
    rc = 0.0 if right < 0.0 else (thrust_max if right > thrust_max else right)
    clipped = np.array([lc, rc])
    return clipped, _mixer_readonly(float(a1)) @ clipped, bool(lc != left or rc != right)
