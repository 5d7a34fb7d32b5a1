"""The impedance law's maths (Eqs. 11–13, method.md §4), without any simulator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from takeapart.control.impedance import (
    ControllerConfig,
    ImpedanceController,
    axis_gain_matrix,
    axis_inertia,
    damping_from_stiffness,
    impedance_wrench,
    jminv_from_mass_matrix,
    limit_torque,
    nullspace_torque,
    posture_torque,
    quaternion_error,
)
from takeapart.control.robot import ImpedanceCommand


def _quat(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def test_quaternion_error_is_the_rotation_vector_from_q_to_q_d() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = _quat(rng.normal(size=3), rng.uniform(-3, 3))
        axis = rng.normal(size=3)
        angle = rng.uniform(0.0, 3.0)
        q_d = _qmul(_quat(axis, angle), q)
        np.testing.assert_allclose(quaternion_error(q_d, q), angle * axis / np.linalg.norm(axis), atol=1e-9)
        # −q_d is the same orientation: the short way round is taken
        np.testing.assert_allclose(quaternion_error(-q_d, q), quaternion_error(q_d, q), atol=1e-9)
    assert np.all(quaternion_error([1, 0, 0, 0], [1, 0, 0, 0]) == 0)


def test_axis_gains_act_along_the_frame_columns() -> None:
    a = 0.4
    r = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    k = np.array([1000.0, 50.0, 7.0])
    kmat = axis_gain_matrix(r, k)
    for i in range(3):
        np.testing.assert_allclose(kmat @ r[:, i], k[i] * r[:, i], atol=1e-9)
    np.testing.assert_allclose(damping_from_stiffness([4.0, 100.0]), [4.0, 20.0])


def test_impedance_wrench_is_k_e_minus_d_v_plus_feedforward() -> None:
    k = np.diag([100.0, 200, 300, 1, 2, 3])
    d = np.diag([10.0, 20, 30, 0.1, 0.2, 0.3])
    f = impedance_wrench([0.01, 0, 0], [0, 0.1, 0], [0, 0, 0.2], [0.5, 0, 0], k, d, np.arange(6.0))
    np.testing.assert_allclose(f, [1.0 + 0, -2.0 + 1, 0 + 2, -0.05 + 3, 0 + 4, 0.6 + 5])


def _random_arm(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(7, 7))
    m = a @ a.T + 7 * np.eye(7)
    j = rng.normal(size=(6, 7))
    return m, j


def test_nullspace_torque_is_dynamically_consistent() -> None:
    m, j = _random_arm(1)
    jminv = jminv_from_mass_matrix(m, j)
    np.testing.assert_allclose(jminv, j @ np.linalg.inv(m), atol=1e-12)
    tau0 = np.random.default_rng(2).normal(size=7)
    tn = nullspace_torque(j, jminv, tau0)
    # no task-space acceleration: J M⁻¹ N τ₀ = 0
    np.testing.assert_allclose(jminv @ tn, 0.0, atol=1e-10)
    # and N is the projector I − Jᵀ Λ J M⁻¹
    lam = np.linalg.inv(j @ np.linalg.inv(m) @ j.T)
    np.testing.assert_allclose(tn, (np.eye(7) - j.T @ lam @ j @ np.linalg.inv(m)) @ tau0, atol=1e-10)


def test_limit_torque_clips_rate_then_magnitude() -> None:
    prev = np.array([0.0, 10.0, 86.5, -86.5, 0.0, 11.9, -11.9])
    tau = np.array([5.0, 9.5, 95.0, -95.0, -0.2, 20.0, -20.0])
    lim = np.array([87.0, 87, 87, 87, 12, 12, 12])
    out = limit_torque(tau, prev, lim, 1.0)
    np.testing.assert_allclose(out, [1.0, 9.5, 87.0, -87.0, -0.2, 12.0, -12.0])


@pytest.mark.parametrize("scaled", [True, False])
def test_the_fused_controller_equals_the_composition_of_the_pure_functions(scaled: bool) -> None:
    m, j = _random_arm(3)
    rng = np.random.default_rng(4)
    cfg = ControllerConfig(
        posture_stiffness=5.0, posture_damping=1.5, torque_rate_limit=1e9, inertia_scaled_damping=scaled
    )
    ctrl = ImpedanceController(7, 0.001, cfg)
    a = 0.7
    r_p = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    r_o = r_p.T
    cmd = ImpedanceCommand(
        position=np.array([0.1, 0.2, 0.3]),
        quaternion=_quat(np.array([0.0, 0.0, 1.0]), 0.3),
        stiffness=np.array([1000.0, 100, 500, 30, 3, 10]),
        frame_position=r_p,
        frame_orientation=r_o,
        wrench=np.array([1.0, -2, 0.5, 0.1, 0, -0.2]),
        damping_ratio=0.8,
    )
    ctrl.set_command(cmd)
    q_n = rng.normal(size=7)
    ctrl.set_posture(q_n)
    ctrl.reset(np.zeros(7))
    p = np.array([0.11, 0.19, 0.28])
    quat = _quat(np.array([0.2, 0.1, 1.0]), 0.1)
    q, qd, bias = rng.normal(size=7), rng.normal(size=7), rng.normal(size=7)
    twist = j @ qd
    jminv = jminv_from_mass_matrix(m, j)
    tau = ctrl.torque(p, quat, twist, q, qd, j, jminv, bias).copy()

    k = np.zeros((6, 6))
    d = np.zeros((6, 6))
    lam = np.linalg.inv(j @ np.linalg.solve(m, j.T))  # task-space inertia Λ
    inertia = np.ones(6)
    if scaled:
        inertia = np.concatenate([axis_inertia(r_p, lam[:3, :3]), axis_inertia(r_o, lam[3:, 3:])])
    dv = damping_from_stiffness(cmd.stiffness, cmd.damping_ratio, inertia)
    k[:3, :3], k[3:, 3:] = axis_gain_matrix(r_p, cmd.stiffness[:3]), axis_gain_matrix(r_o, cmd.stiffness[3:])
    d[:3, :3], d[3:, 3:] = axis_gain_matrix(r_p, dv[:3]), axis_gain_matrix(r_o, dv[3:])
    f = impedance_wrench(
        cmd.position - p, twist[:3], quaternion_error(cmd.quaternion, quat), twist[3:], k, d, cmd.wrench
    )
    tau0 = posture_torque(q, qd, q_n, 5.0, 1.5)
    expected = limit_torque(
        j.T @ f + bias + nullspace_torque(j, jminv, tau0), np.zeros(7), cfg.torque_limits, 1e9
    )
    np.testing.assert_allclose(tau, expected, atol=1e-9)


def test_the_reported_wrench_is_the_task_wrench_without_the_null_space_term() -> None:
    """``wrench`` is F of Eqs. 12–13 (K e − D ẋ + f_c), not F − Λ J M⁻¹ τ₀, whatever the posture pull."""
    m, j = _random_arm(3)
    rng = np.random.default_rng(7)
    ctrl = ImpedanceController(
        7, 0.001, ControllerConfig(torque_rate_limit=1e9, inertia_scaled_damping=False)
    )
    cmd = ImpedanceCommand(
        position=np.array([0.1, 0.0, 0.0]),
        quaternion=np.array([1.0, 0, 0, 0]),
        stiffness=np.full(6, 100.0),
        wrench=np.array([0.5, 0, 0, 0, 0.1, 0]),
    )
    ctrl.set_command(cmd)
    ctrl.set_posture(rng.normal(size=7))  # a posture far from q: a large τ₀
    ctrl.reset(np.zeros(7))
    q = rng.normal(size=7)
    ctrl.torque(
        np.zeros(3),
        np.array([1.0, 0, 0, 0]),
        np.zeros(6),
        q,
        np.zeros(7),
        j,
        jminv_from_mass_matrix(m, j),
        np.zeros(7),
    )
    np.testing.assert_allclose(ctrl.wrench, [10.5, 0, 0, 0, 0.1, 0], atol=1e-12)


def test_the_rate_limit_spreads_a_torque_step_over_periods() -> None:
    ctrl = ImpedanceController(7, 0.001)
    ctrl.set_command(
        ImpedanceCommand(
            position=np.array([0.1, 0, 0]), quaternion=np.array([1.0, 0, 0, 0]), stiffness=np.full(6, 1e4)
        )
    )
    ctrl.reset(np.zeros(7))
    j = np.hstack([np.eye(6), np.zeros((6, 1))])
    args = (np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(6), np.zeros(7), np.zeros(7), j, j, np.zeros(7))
    first = ctrl.torque(*args).copy()
    assert np.max(np.abs(first)) == pytest.approx(1.0)  # 1000 N·m/s × 1 ms
    for _ in range(200):
        last = ctrl.torque(*args)
    assert last[0] == pytest.approx(87.0)  # then the magnitude limit of joint 1


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("stiffness", np.array([1.0, 2, 3]), "shape"),
        ("stiffness", np.array([1.0, 2, 3, 4, 5, -6]), "≥ 0"),
        ("quaternion", np.array([1.0, 1, 0, 0]), "unit quaternion"),
        ("position", np.array([0.0, np.nan, 0]), "finite"),
        ("frame_position", np.diag([1.0, 1, -1]), "rotation matrix"),
        ("damping_ratio", -0.5, "≥ 0"),
        ("damping_ratio", math.inf, "finite"),  # was accepted: ∞ · 0 velocity gave NaN torques
        ("damping_ratio", "1.0", "finite"),  # was read by float() without a word
    ],
)
def test_a_malformed_command_is_refused_naming_the_field(field: str, value: np.ndarray, message: str) -> None:
    kwargs = {"position": np.zeros(3), "quaternion": np.array([1.0, 0, 0, 0]), "stiffness": np.ones(6)}
    kwargs[field] = value
    ctrl = ImpedanceController(7, 0.001)
    with pytest.raises(ValueError, match=field) as exc:
        ctrl.set_command(ImpedanceCommand(**kwargs))  # type: ignore[arg-type]
    assert message in str(exc.value)


def test_cached_gain_blocks_follow_every_change_of_frame_stiffness_or_damping() -> None:
    m, j = _random_arm(5)
    jminv = jminv_from_mass_matrix(m, j)
    rng = np.random.default_rng(6)
    args = (
        np.array([0.01, -0.02, 0.03]),
        _quat(np.array([1.0, 2.0, 3.0]), 0.2),
        rng.normal(size=6),
        rng.normal(size=7),
        rng.normal(size=7),
        j,
        jminv,
        np.zeros(7),
    )

    def rz(a: float) -> np.ndarray:
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    base = {"position": np.zeros(3), "quaternion": np.array([1.0, 0, 0, 0]), "stiffness": np.arange(1.0, 7.0)}
    variants = [
        {},
        {"frame_position": rz(0.3)},
        {"frame_position": rz(0.3), "frame_orientation": rz(-0.5)},
        {"frame_position": rz(0.3), "frame_orientation": rz(-0.5), "damping_ratio": 0.4},
        {"frame_position": rz(0.3), "stiffness": np.arange(2.0, 8.0)},
    ]
    cached = ImpedanceController(7, 0.001, ControllerConfig(torque_rate_limit=1e9))
    for change in variants:
        cmd = ImpedanceCommand(**{**base, **change})  # type: ignore[arg-type]
        fresh = ImpedanceController(7, 0.001, ControllerConfig(torque_rate_limit=1e9))
        fresh.set_command(cmd)
        cached.set_command(cmd)
        cached.reset(np.zeros(7))
        np.testing.assert_allclose(cached.torque(*args), fresh.torque(*args), atol=1e-12)


def test_a_command_is_a_value():
    cmd = ImpedanceCommand(position=np.zeros(3), quaternion=np.array([1.0, 0, 0, 0]), stiffness=np.ones(6))
    with pytest.raises(dataclasses.FrozenInstanceError):
        cmd.stiffness = np.zeros(6)  # type: ignore[misc]
    softer = dataclasses.replace(cmd, damping_ratio=0.5)
    assert softer.damping_ratio == 0.5
    assert cmd.damping_ratio == 1.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("inertia_refresh", math.inf),
        ("posture_stiffness", math.inf),
        ("posture_damping", math.inf),
        ("torque_limits", (87.0, 87.0, 87.0, math.nan, 12.0, 12.0, 12.0)),
        ("torque_limits", (math.inf,) * 7),
    ],
)
def test_a_controller_config_that_would_break_the_law_is_refused_naming_the_field(field: str, value) -> None:
    """An infinite refresh was an OverflowError when the controller was made; an infinite posture gain
    gave NaN torques (∞ · 0); a NaN torque limit clipped nothing."""
    with pytest.raises(ValueError, match=rf"^{field} = .*expected (a )?finite"):
        ControllerConfig(**{field: value})


@pytest.mark.parametrize("dt", [0.0, -0.001, math.nan, math.inf])
def test_a_control_period_that_is_no_period_is_refused(dt: float) -> None:
    """0 was a ZeroDivisionError, NaN "cannot convert float NaN to integer"; a negative period was
    taken, and its negative torque step made the rate limiter move every torque by 1 N·m a period
    whatever the law asked."""
    with pytest.raises(ValueError, match=r"^dt = .*: expected the control period in seconds"):
        ImpedanceController(7, dt)
