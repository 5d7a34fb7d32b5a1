"""Properties of the Cartesian DMP (method.md §3; issue 3): imitation, goal, stepping, temporal scaling,
phase stopping, reversal, switching, serialisation, bad input, and a side-by-side with movement_primitives."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.typing import NDArray

from takeapart.primitives import CartesianDMP, PrimitiveInputError, reverse_phase
from takeapart.primitives.quaternion import quat_exp, quat_mul, rotation_error

DURATION = 3.0
RATE = 1000.0
NOISE_POS = 1e-4  # 0.1 mm
NOISE_ROT = math.radians(0.1)


def reference_trajectory() -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """3 s at 1 kHz: a curved 3-D path and a 90° rotation about a tilted axis, from rest to rest."""
    t = np.arange(round(DURATION * RATE) + 1) / RATE
    s = t / DURATION
    s = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum jerk
    p = np.column_stack([0.1 * s, 0.05 * np.sin(np.pi * s), 0.03 * (1 - np.cos(np.pi * s))])
    axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    q = quat_mul(quat_exp([0.0, 0.0, 0.2]), quat_exp(0.5 * math.radians(90.0) * s[:, None] * axis))
    return t, p, q


def noisy(p: NDArray[np.float64], q: NDArray[np.float64], seed: int = 0) -> tuple[NDArray, NDArray]:
    rng = np.random.default_rng(seed)
    p_n = p + rng.normal(0.0, NOISE_POS, p.shape)
    q_n = quat_mul(quat_exp(0.5 * rng.normal(0.0, NOISE_ROT, (len(q), 3))), q)
    return p_n, q_n


def rms_errors(p: NDArray, q: NDArray, p_ref: NDArray, q_ref: NDArray) -> tuple[float, float]:
    """RMS position error (m) and RMS rotation error (degrees)."""
    ep = np.linalg.norm(p - p_ref, axis=1)
    eq = np.linalg.norm(rotation_error(q, q_ref), axis=1)
    return float(np.sqrt(np.mean(ep**2))), math.degrees(float(np.sqrt(np.mean(eq**2))))


@pytest.fixture(scope="module")
def trajectory() -> tuple[NDArray, NDArray, NDArray]:
    return reference_trajectory()


@pytest.fixture(scope="module")
def dmp(trajectory: tuple[NDArray, NDArray, NDArray]) -> CartesianDMP:
    t, p, q = trajectory
    return CartesianDMP.fit(t, *noisy(p, q))


def test_defaults_follow_method(dmp: CartesianDMP) -> None:
    assert dmp.n_kernels == 30  # max(20, 10 per second)
    assert (dmp.alpha_z, dmp.beta_z, dmp.alpha_x) == (48.0, 12.0, 2.0)
    assert dmp.tau == pytest.approx(DURATION)
    assert dmp.centers[0] == 1.0
    assert dmp.centers[-1] == pytest.approx(math.exp(-2.0))


def test_noisy_fit_reproduces_the_trajectory(trajectory: tuple, dmp: CartesianDMP) -> None:
    t, p, q = trajectory
    roll = dmp.rollout(1.0 / RATE)
    assert len(roll.times) == len(t)
    pos_rms, rot_rms = rms_errors(roll.positions, roll.quaternions, p, q)
    assert pos_rms <= 1e-3
    assert rot_rms <= 0.5


def test_irregular_sampling_and_sign_flips(trajectory: tuple) -> None:
    t, p, q = trajectory
    rng = np.random.default_rng(3)
    keep = np.sort(
        np.concatenate([[0, len(t) - 1], rng.choice(np.arange(1, len(t) - 1), 1500, replace=False)])
    )
    t_i = t[keep] + np.concatenate([[0.0], rng.uniform(-2e-4, 2e-4, len(keep) - 2), [0.0]])
    p_n, q_n = noisy(p[keep], q[keep], seed=4)
    q_n *= rng.choice([-1.0, 1.0], len(q_n))[:, None]  # q and −q are the same orientation
    roll = CartesianDMP.fit(t_i, p_n, q_n).rollout(1.0 / RATE)
    pos_rms, rot_rms = rms_errors(roll.positions, roll.quaternions, p, q)
    assert pos_rms <= 1e-3
    assert rot_rms <= 0.5


def test_reaches_the_goal(dmp: CartesianDMP) -> None:
    roll = dmp.rollout(1e-3, duration=4 * DURATION)
    assert np.linalg.norm(roll.positions[-1] - dmp.goal_position) < 1e-5
    assert np.linalg.norm(rotation_error(roll.quaternions[-1], dmp.goal_quaternion)) < 1e-5
    assert np.linalg.norm(roll.velocities[-1]) < 1e-5
    assert roll.positions[0] == pytest.approx(dmp.start_position, abs=0)


def test_stepping_equals_rollout(dmp: CartesianDMP) -> None:
    roll = dmp.rollout(2e-3)
    state = dmp.start_state()
    for i in range(1, len(roll.times)):
        dmp.step(state, 2e-3)
        if i % 97 == 0 or i == len(roll.times) - 1:
            np.testing.assert_array_equal(state.position, roll.positions[i])
            np.testing.assert_array_equal(state.quaternion, roll.quaternions[i])
            assert state.x == roll.phase[i]
    assert state.time == pytest.approx(roll.times[-1])


def test_phase_decays_exactly(dmp: CartesianDMP) -> None:
    roll = dmp.rollout(1e-3)
    np.testing.assert_allclose(roll.phase, np.exp(-dmp.alpha_x * roll.times / dmp.tau), rtol=1e-12)


def _pose_at_phase(roll, x: NDArray) -> tuple[NDArray, NDArray]:  # type: ignore[no-untyped-def]
    """Interpolate the rollout's pose at phases ``x`` (the phase is monotone, log-linear in time)."""
    u = -np.log(roll.phase)
    ux = -np.log(x)
    p = np.column_stack([np.interp(ux, u, roll.positions[:, i]) for i in range(3)])
    q = np.column_stack([np.interp(ux, u, roll.quaternions[:, i]) for i in range(4)])
    return p, q / np.linalg.norm(q, axis=1, keepdims=True)


def test_temporal_scaling_keeps_the_path(dmp: CartesianDMP) -> None:
    dt = 1e-3
    nominal = dmp.rollout(dt)

    def nu_of(t: float) -> float:  # slow down, stop for 0.5 s, resume slowly, then full speed
        if t < 0.6:
            return 1.0
        if t < 1.0:
            return 1.0 - (t - 0.6) / 0.4 * 0.8
        if t < 1.5:
            return 0.2
        if t < 2.0:
            return 0.0
        if t < 3.0:
            return 0.4 + 0.3 * math.sin(5 * t) ** 2
        return 1.0

    state = dmp.start_state()
    xs, ps, qs, stopped = [], [], [], []
    while state.x > nominal.phase[-1]:
        t = state.time
        before = state.position.copy()
        dmp.step(state, dt, nu=nu_of(t))
        if 1.5 <= t < 2.0:
            stopped.append(np.array_equal(before, state.position))
        xs.append(state.x)
        ps.append(state.position.copy())
        qs.append(state.quaternion.copy())
    assert all(stopped)
    assert len(stopped) == 500
    assert state.time > DURATION + 1.0  # slower, not faster
    x = np.array(xs)
    p_ref, q_ref = _pose_at_phase(nominal, np.clip(x, nominal.phase[-1], 1.0))
    dev_p = np.linalg.norm(np.array(ps) - p_ref, axis=1).max()
    dev_q = math.degrees(np.linalg.norm(rotation_error(np.array(qs), q_ref), axis=1).max())
    assert dev_p < 0.2e-3
    assert dev_q < 0.1


def test_phase_stopping_slows_on_tracking_error_and_keeps_the_path(dmp: CartesianDMP) -> None:
    dt = 1e-3
    nominal = dmp.rollout(dt)
    state = dmp.start_state()
    stuck = dmp.start_position.copy()
    for _ in range(1000):
        dmp.step(state, dt, actual_position=stuck)  # the robot does not follow
    # the tracking error grows, so the phase lags the nominal one, which is at x(1 s)
    assert state.x > nominal.phase[1000] * 1.02
    error = np.linalg.norm(state.position - stuck)
    assert state.x < 1.0
    assert error > 0.0
    p_ref, _ = _pose_at_phase(nominal, np.array([state.x]))
    assert np.linalg.norm(state.position - p_ref[0]) < 0.2e-3
    # the orientation error slows it as well
    s2 = dmp.start_state()
    dmp.step(s2, dt, actual_quaternion=quat_mul(quat_exp([0.1, 0.0, 0.0]), dmp.start_quaternion))
    s3 = dmp.start_state()
    dmp.step(s3, dt)
    # quat_exp([0.1, 0, 0]) turns by 0.2 rad; the default α_pq = 100 rad⁻²
    assert math.log(s2.x) == pytest.approx(math.log(s3.x) / (1.0 + 100.0 * 0.2**2), rel=1e-9)
    # both errors add up in one divisor, 1 + α_px ‖p̃ − p‖² + α_pq ‖e_ω‖²; 5 mm alone halves the speed
    s4 = dmp.start_state()
    off = dmp.start_position + np.array([0.005, 0.0, 0.0])
    dmp.step(
        s4,
        dt,
        actual_position=off,
        actual_quaternion=quat_mul(quat_exp([0.1, 0.0, 0.0]), dmp.start_quaternion),
    )
    assert math.log(s4.x) == pytest.approx(
        math.log(s3.x) / (1.0 + 4.0e4 * 0.005**2 + 100.0 * 0.2**2), rel=1e-9
    )
    s5 = dmp.start_state()
    dmp.step(s5, dt, actual_position=off)
    assert math.log(s5.x) == pytest.approx(math.log(s3.x) / 2.0, rel=1e-9)


def test_phase_stopping_takes_the_measured_quaternion_in_either_sign(dmp: CartesianDMP) -> None:
    """q̃ and −q̃ are the same orientation (a simulator or sensor may report either): the tracking error
    is the shorter rotation, 0.2 rad here, not the 2π − 0.2 rad of the other hemisphere."""
    measured = quat_mul(quat_exp([0.1, 0.0, 0.0]), dmp.start_quaternion)
    a, b, nominal = dmp.start_state(), dmp.start_state(), dmp.start_state()
    dmp.step(a, 1e-3, actual_quaternion=measured)
    dmp.step(b, 1e-3, actual_quaternion=-measured)
    dmp.step(nominal, 1e-3)
    np.testing.assert_array_equal(a._buf, b._buf)
    assert a.x == b.x
    assert math.log(b.x) == pytest.approx(math.log(nominal.x) / (1.0 + 100.0 * 0.2**2), rel=1e-9)


def test_step_refuses_bad_arguments(dmp: CartesianDMP) -> None:
    state = dmp.start_state()
    for dt, nu in ((0.0, 1.0), (-1e-3, 1.0), (1e-3, -0.1), (1e-3, float("nan"))):
        with pytest.raises(PrimitiveInputError, match="dt, nu"):
            dmp.step(state, dt, nu=nu)


def test_reverse_retraces_the_path(dmp: CartesianDMP) -> None:
    rev = dmp.reversed()
    assert rev.tau == dmp.tau
    assert rev.n_kernels == dmp.n_kernels
    np.testing.assert_array_equal(rev.start_position, dmp.goal_position)
    np.testing.assert_array_equal(rev.goal_position, dmp.start_position)
    fwd = dmp.rollout(1e-3)
    back = rev.rollout(1e-3)
    pos_rms, rot_rms = rms_errors(
        back.positions[::-1], back.quaternions[::-1], fwd.positions, fwd.quaternions
    )
    assert pos_rms <= 1e-3
    assert rot_rms <= 0.5
    # the phase map: x_f(τ − t) · x_r(t) = e^{−α_x}
    np.testing.assert_allclose(fwd.phase[::-1] * back.phase, math.exp(-dmp.alpha_x), rtol=1e-9)
    np.testing.assert_allclose(reverse_phase(reverse_phase(0.3)), 0.3, rtol=1e-15)


def test_switch_keeps_the_pose_continuous_and_retraces(dmp: CartesianDMP) -> None:
    rev = dmp.reversed()
    dt = 1e-3
    fwd = dmp.rollout(dt)
    state = dmp.start_state()
    for _ in range(1300):  # mid-motion, at speed
        dmp.step(state, dt)
    speed = np.linalg.norm(state.z) / dmp.tau
    assert speed > 0.02
    switched = dmp.switch_state(state, to=rev)
    np.testing.assert_array_equal(switched.position, state.position)
    np.testing.assert_array_equal(switched.quaternion, state.quaternion)
    np.testing.assert_array_equal(switched.z, -state.z)
    assert np.linalg.norm(state.eta) / dmp.tau > 0.1  # turning as well (rad/s)
    np.testing.assert_array_equal(switched.eta, -state.eta)  # the angular velocity reverses too
    assert switched.x * state.x == pytest.approx(math.exp(-dmp.alpha_x))
    before = switched.position.copy()
    rev.step(switched, dt)
    moved = np.linalg.norm(switched.position - before)
    assert moved < 0.1e-3
    assert moved <= speed * dt * 1.01  # one step of motion, no jump on top
    # it goes back along the path: after 0.5 s it is near where the forward run was 0.5 s earlier
    for _ in range(499):
        rev.step(switched, dt)
    assert np.linalg.norm(switched.position - fwd.positions[800]) < 1e-3
    # and back again
    again = rev.switch_state(switched, to=dmp)
    assert again.x == pytest.approx(math.exp(-2.0) / switched.x)
    before = again.position.copy()
    dmp.step(again, dt)
    assert np.linalg.norm(again.position - before) < 0.1e-3


def test_switch_to_a_dmp_of_another_duration_reverses_the_velocity_and_clamps_the_phase(
    dmp: CartesianDMP,
) -> None:
    """z' = −z τ'/τ and η' = −η τ'/τ: the velocity ṗ = z/τ and ω = η/τ reverse whatever the two
    durations (the tests above switch between DMPs of equal τ, where the ratio is 1); and a forward run
    past τ (x < e^{−α_x}) switches to the other's start, x' = 1, not past it."""
    slower = CartesianDMP.from_dict({**dmp.to_dict(), "tau": 2.5 * dmp.tau})
    state = dmp.start_state()
    for _ in range(1300):
        dmp.step(state, 1e-3)
    switched = dmp.switch_state(state, to=slower)
    np.testing.assert_allclose(switched.z / slower.tau, -state.z / dmp.tau, rtol=1e-15)
    np.testing.assert_allclose(switched.eta / slower.tau, -state.eta / dmp.tau, rtol=1e-15)
    assert np.linalg.norm(state.eta) > 0.0
    back = slower.switch_state(switched, to=dmp)
    np.testing.assert_allclose(back.z, state.z, rtol=1e-15)
    np.testing.assert_allclose(back.eta, state.eta, rtol=1e-15)
    for _ in range(2500):  # on to 3.8 s, past τ = 3 s
        dmp.step(state, 1e-3)
    assert state.x < math.exp(-dmp.alpha_x)
    assert dmp.switch_state(state, to=slower).x == 1.0


def test_switch_to_a_dmp_of_the_other_quaternion_sign_turns_the_short_way(trajectory: tuple) -> None:
    """A reverse DMP fitted to the reversed samples of a recording whose quaternions change sign (q and
    −q are one orientation) has its quaternions in the other hemisphere. Switched to, the state took the
    forward's sign, and the reverse's goal term, which takes no hemisphere choice, turned the remaining
    45° the long way round, 315°, passing 180° from where it was."""
    t, p, q = trajectory
    forward = CartesianDMP.fit(t, p, q)
    same = CartesianDMP.fit(t, p[::-1], q[::-1])
    other = CartesianDMP.fit(t, p[::-1], -q[::-1])
    assert float(same.goal_quaternion @ other.goal_quaternion) < 0.0
    turned = []
    for rev in (same, other):
        state = forward.start_state()
        for _ in range(1500):
            forward.step(state, 1e-3)
        switched = forward.switch_state(state, to=rev)
        assert np.linalg.norm(rotation_error(switched.quaternion, state.quaternion)) < 1e-15  # same pose
        worst = 0.0
        for _ in range(1500):
            rev.step(switched, 1e-3)
            worst = max(worst, float(np.linalg.norm(rotation_error(switched.quaternion, state.quaternion))))
        turned.append(math.degrees(worst))
    assert turned[0] == pytest.approx(45.0, abs=0.5)  # back to the start orientation, 45° away
    assert turned[1] == pytest.approx(turned[0], abs=0.1)


def test_switch_refuses_another_phase(dmp: CartesianDMP) -> None:
    d = dmp.to_dict()
    d["alpha_x"] = 3.0
    other = CartesianDMP.from_dict(d)
    with pytest.raises(PrimitiveInputError, match="alpha_x"):
        dmp.switch_state(dmp.start_state(), to=other)


def test_round_trip_is_exact(dmp: CartesianDMP) -> None:
    d = dmp.to_dict()
    assert all(isinstance(v, (int, float, str, np.ndarray)) for v in d.values())
    again = CartesianDMP.from_dict(d)
    a, b = dmp.rollout(1e-3), again.rollout(1e-3)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.quaternions, b.quaternions)
    # through JSON (lists of floats), as a skill file may store it
    text = json.dumps({k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in d.items()})
    c = CartesianDMP.from_dict(json.loads(text)).rollout(1e-3)
    np.testing.assert_array_equal(a.positions, c.positions)
    np.testing.assert_array_equal(a.quaternions, c.quaternions)


def test_from_dict_refuses_bad_dicts(dmp: CartesianDMP) -> None:
    d = dmp.to_dict()
    with pytest.raises(PrimitiveInputError, match="kind"):
        CartesianDMP.from_dict({**d, "kind": "PhaseSignal"})
    missing = dict(d)
    del missing["weights"]
    with pytest.raises(PrimitiveInputError, match="weights"):
        CartesianDMP.from_dict(missing)
    with pytest.raises(PrimitiveInputError, match="n_kernels"):
        CartesianDMP.from_dict({**d, "n_kernels": 31})


@pytest.mark.parametrize(
    ("mutate", "argument"),
    [
        (lambda t, p, q: (t, p[:-1], q), "positions"),
        (lambda t, p, q: (t, p, q[:-5]), "quaternions"),
        (lambda t, p, q: (t[:10], p[:10], q[:10]), "times: 10 samples are fewer than the 20 kernels"),
        (lambda t, p, q: (np.where(np.arange(len(t)) == 50, t[49], t), p, q), "times"),
        (lambda t, p, q: (t[::-1], p, q), "strictly increasing"),
        (lambda t, p, q: (np.where(np.arange(len(t)) == 7, np.nan, t), p, q), "times"),
        (lambda t, p, q: (t, np.where(np.arange(len(t))[:, None] == 7, np.nan, p), q), "positions"),
        (lambda t, p, q: (t, p, np.where(np.arange(len(t))[:, None] == 7, np.nan, q)), "quaternions"),
        (lambda t, p, q: (t, p, 2.0 * q), "quaternions: not a unit quaternion"),
    ],
)
def test_fit_refuses_bad_input_by_name(trajectory: tuple, mutate, argument: str) -> None:  # type: ignore[no-untyped-def]
    t, p, q = trajectory
    with pytest.raises(PrimitiveInputError, match=argument) as info:
        CartesianDMP.fit(*mutate(t[:300], p[:300], q[:300]))
    assert isinstance(info.value, ValueError)


def test_fit_refuses_more_kernels_than_samples(trajectory: tuple) -> None:
    t, p, q = trajectory
    with pytest.raises(PrimitiveInputError, match="fewer than the 50 kernels"):
        CartesianDMP.fit(t[:40], p[:40], q[:40], n_kernels=50)


def _turn(degrees: float, seed: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """A 2 s minimum-jerk turn by ``degrees`` about a tilted axis, with 0.1° orientation noise."""
    t = np.linspace(0.0, 2.0, 2001)
    s = t / 2.0
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    q = quat_exp(0.5 * math.radians(degrees) * s[:, None] * axis)
    noise = quat_exp(0.5 * math.radians(0.1) * np.random.default_rng(seed).normal(size=(len(t), 3)))
    return t, np.zeros((len(t), 3)), quat_mul(noise, q)


@pytest.mark.parametrize("degrees", [90.0, 170.0])
def test_a_long_turn_about_a_tilted_axis_is_reproduced(degrees: float) -> None:
    t, p, q = _turn(degrees, seed=3)
    roll = CartesianDMP.fit(t, p, q).rollout(1e-3)
    _, rot_rms = rms_errors(roll.positions, roll.quaternions, p, q)
    assert rot_rms < 0.2


def test_a_turn_of_more_than_180_degrees_to_the_goal_is_refused() -> None:
    # Past 180° to go the goal term repels across the axis: a 0.1° disturbance grows to degrees.
    t, p, q = _turn(270.0, seed=3)
    with pytest.raises(PrimitiveInputError, match="270° from its goal orientation"):
        CartesianDMP.fit(t, p, q)


def test_no_worse_than_movement_primitives(trajectory: tuple) -> None:
    import movement_primitives.dmp as mp_dmp  # a [dev] dependency: missing, the test fails, not skips

    t, p, q = trajectory
    p_n, q_n = noisy(p, q, seed=11)
    ours = CartesianDMP.fit(t, p_n, q_n)
    theirs = mp_dmp.CartesianDMP(execution_time=DURATION, dt=1e-3, n_weights_per_dim=ours.n_kernels)
    theirs.imitate(t, np.hstack([p_n, q_n]))
    _, y = theirs.open_loop()
    n = min(len(y), len(t))
    roll = ours.rollout(1e-3)
    ours_err = rms_errors(roll.positions[:n], roll.quaternions[:n], p[:n], q[:n])
    theirs_err = rms_errors(y[:n, :3], y[:n, 3:], p[:n], q[:n])
    assert ours.weights.size == theirs.get_weights().size
    assert ours_err[0] <= theirs_err[0]
    assert ours_err[1] <= theirs_err[1]


@pytest.mark.parametrize("duration", [0.2, 0.5, 10.0])
def test_short_and_long_edges(duration: float) -> None:
    """The low-pass never cuts below the kernel rate, so a fast 0.2 s edge is not flattened."""
    t = np.arange(round(duration * RATE) + 1) / RATE
    s = t / duration
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = np.column_stack([0.05 * s, 0.02 * np.sin(np.pi * s), np.zeros_like(s)])
    q = quat_exp(0.5 * 1.0 * s[:, None] * np.array([0.0, 0.0, 1.0]))
    d = CartesianDMP.fit(t, *noisy(p, q, seed=7))
    assert d.n_kernels == max(20, math.ceil(10 * duration))
    roll = d.rollout(1.0 / RATE)
    pos_rms, rot_rms = rms_errors(roll.positions, roll.quaternions, p, q)
    assert pos_rms <= 1e-3
    assert rot_rms <= 0.5


def test_rollout_matches_an_independent_integration_of_the_equations(dmp: CartesianDMP) -> None:
    """Integrate the DMP's ODE (module docstring of dmp.py) with scipy's RK45 at tight tolerances, from
    the equations alone, and compare with the semi-implicit Euler rollout at 1 ms."""
    from scipy.integrate import solve_ivp

    from takeapart.primitives import quat_conj, quat_log, rbf_activations

    a, b, tau = dmp.alpha_z, dmp.beta_z, dmp.tau

    def rhs(_t: float, y: NDArray) -> NDArray:
        p, z, q, eta, x = y[:3], y[3:6], y[6:10], y[10:13], y[13]
        f = x * rbf_activations(x, dmp.centers, dmp.widths) @ dmp.weights
        goal_q = 2.0 * quat_log(quat_mul(dmp.goal_quaternion, quat_conj(q / np.linalg.norm(q))))
        dz = (a * (b * (dmp.goal_position - p) - z) + f[:3]) / tau
        deta = (a * (b * goal_q - eta) + f[3:]) / tau
        dq = 0.5 * quat_mul(np.concatenate([[0.0], eta / tau]), q)
        return np.concatenate([z / tau, dz, dq, deta, [-dmp.alpha_x * x / tau]])

    y0 = np.concatenate([dmp.start_position, np.zeros(3), dmp.start_quaternion, np.zeros(3), [1.0]])
    times = np.linspace(0.0, tau, 31)
    sol = solve_ivp(rhs, (0.0, tau), y0, t_eval=times, rtol=1e-10, atol=1e-12)
    roll = dmp.rollout(1e-3)
    idx = np.round(times / 1e-3).astype(int)
    q_ref = sol.y[6:10].T / np.linalg.norm(sol.y[6:10].T, axis=1, keepdims=True)
    assert np.max(np.linalg.norm(roll.positions[idx] - sol.y[:3].T, axis=1)) < 0.05e-3
    assert math.degrees(np.max(np.linalg.norm(rotation_error(roll.quaternions[idx], q_ref), axis=1))) < 0.05
    np.testing.assert_allclose(roll.phase[idx], sol.y[13], rtol=1e-8)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"dt": math.inf},
        {"nu": math.nan},
        {"nu": math.inf},
        {"actual_position": [math.nan, 0.0, 0.0]},
        {"actual_position": [0.02, 0.0, 0.0], "alpha_px": -1e4},
    ],
)
def test_step_refuses_what_would_corrupt_the_state(trajectory: tuple, kwargs: dict) -> None:
    t, p, q = trajectory
    dmp = CartesianDMP.fit(t, p, q)
    state = dmp.start_state()
    before = (state.x, state.time, state.position.copy())
    args = {"dt": 1e-3, "nu": 1.0, **kwargs}
    with pytest.raises(PrimitiveInputError):
        dmp.step(state, args.pop("dt"), args.pop("nu"), **args)
    assert (state.x, state.time) == before[:2]
    np.testing.assert_array_equal(state.position, before[2])


def _short_dmp() -> CartesianDMP:
    """20 samples at 1 kHz: τ = 19 ms, so α_z h / τ = 2.5 at h = 1 ms (past the stability bound 1.657)."""
    t = np.arange(20) * 1e-3
    s = 0.5 - 0.5 * np.cos(np.pi * t / t[-1])
    return CartesianDMP.fit(t, np.c_[0.01 * s, 0 * s, 0 * s], np.tile([1.0, 0.0, 0.0, 0.0], (20, 1)))


def test_step_refuses_a_step_at_which_the_integration_diverges() -> None:
    from takeapart.primitives.dmp import stable_step_ratio

    d = _short_dmp()
    assert stable_step_ratio(48.0, 12.0) == pytest.approx(4.0 / (1.0 + math.sqrt(2.0)))
    with pytest.raises(PrimitiveInputError, match=r"dt, nu: .*use a smaller step"):
        d.rollout(1e-3, duration=0.2)  # diverged to 1e81 m
    state = d.start_state()
    with pytest.raises(PrimitiveInputError, match="use a smaller step"):
        d.step(state, 1e-3)
    assert state.time == 0.0
    assert state.x == 1.0
    d.step(state, 1e-3, nu=0.25)  # the integrated step ν dt is what counts
    end = d.rollout(1e-4, duration=0.2).positions[-1]
    np.testing.assert_allclose(end, [0.01, 0.0, 0.0], atol=1e-6)
    # the bound itself: just below it a step is taken, at it refused
    h = stable_step_ratio(d.alpha_z, d.beta_z) * d.tau / d.alpha_z
    d.step(d.start_state(), h * (1.0 - 1e-9))
    with pytest.raises(PrimitiveInputError, match="use a smaller step"):
        d.step(d.start_state(), h)


def test_the_bound_holds_where_the_integration_stops_being_stable() -> None:
    """Zero weights, p − g = 1 m: the error shrinks just below the bound and grows just above it."""
    from takeapart.primitives.dmp import stable_step_ratio

    for beta_z in (12.0, 48.0, 500.0):
        d = CartesianDMP(
            tau=1.0,
            start_position=[1.0, 0.0, 0.0],
            start_quaternion=[1.0, 0.0, 0.0, 0.0],
            goal_position=[0.0, 0.0, 0.0],
            goal_quaternion=[1.0, 0.0, 0.0, 0.0],
            weights=np.zeros((20, 6)),
            beta_z=beta_z,
        )
        assert d.beta_z == beta_z  # else the three cases are one
        u = stable_step_ratio(d.alpha_z, d.beta_z)
        state = d.start_state()
        for _ in range(3000):
            d.step(state, 0.99 * u / d.alpha_z)
        assert abs(state.position[0]) < 1e-3
        # past it the same recursion grows (integrated here by hand: step refuses it)
        c = 1.01 * u / d.alpha_z
        p, z = 1.0, 0.0
        for _ in range(3000):
            z += c * (d.alpha_z * (d.beta_z * (0.0 - p) - z))
            p += c * z
        assert abs(p) > 1.0


def test_reversed_refits_a_short_edge_on_a_stable_rollout() -> None:
    """τ = 19 ms: at the old step τ/N = τ/20 the refit's rollout had α_z h / τ = 2.4 and diverged."""
    d = _short_dmp()
    rev = d.reversed()
    roll = rev.rollout(1e-5)
    assert np.all(np.isfinite(rev.weights))
    np.testing.assert_allclose(roll.positions[0], d.goal_position, atol=1e-12)
    np.testing.assert_allclose(roll.positions[-1], d.start_position, atol=1e-4)
    forward = d.rollout(1e-5)
    # it retraces the forward path backwards
    assert np.max(np.abs(roll.positions[::-1, 0] - forward.positions[:, 0])) < 3e-4


def test_a_start_in_the_other_hemisphere_from_the_goal_is_refused(dmp: CartesianDMP) -> None:
    """−q is the rotation q, but the goal term takes no hemisphere choice: from −g a DMP turned by 360°."""
    d = dmp.to_dict()
    with pytest.raises(PrimitiveInputError, match=r"start_quaternion: .*flip the start's sign"):
        CartesianDMP.from_dict({**d, "start_quaternion": -d["start_quaternion"]})
    goal = np.array([1.0, 0.0, 0.0, 0.0])
    kwargs = {
        "tau": 1.0,
        "start_position": [0.0, 0.0, 0.0],
        "goal_position": [0.0, 0.0, 0.0],
        "goal_quaternion": goal,
        "weights": np.zeros((20, 6)),
    }
    with pytest.raises(PrimitiveInputError, match="start_quaternion"):
        CartesianDMP(start_quaternion=-quat_exp([0.0, 0.0, 0.1]), **kwargs)  # type: ignore[arg-type]
    # at the same rotation, with the goal's sign, it stays
    stays = CartesianDMP(start_quaternion=goal, **kwargs)  # type: ignore[arg-type]
    np.testing.assert_allclose(stays.rollout(1e-3).quaternions[-1], goal, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"alpha_px": -1e4}, "alpha_px = -10000.0: expected a finite phase-stopping gain ≥ 0"),
        ({"alpha_px": -1e4, "actual_position": "start"}, "alpha_px"),  # was ZeroDivisionError
        ({"alpha_pq": math.nan, "actual_quaternion": "start"}, "alpha_pq"),
        ({"alpha_pq": math.inf}, "alpha_pq"),
        ({"alpha_px": "4e4"}, "alpha_px"),
        ({"actual_position": [0.0, 0.0]}, r"actual_position: expected shape \(3,\), got \(2,\)"),
        ({"actual_position": np.zeros((3, 1))}, "actual_position"),
        ({"actual_position": ["a", "b", "c"]}, "actual_position"),
        ({"actual_position": [math.inf, 0.0, 0.0]}, "actual_position"),  # was a silent stop
        ({"actual_quaternion": [1.0, 0.0, 0.0]}, r"actual_quaternion: expected shape \(4,\)"),
        ({"actual_quaternion": [0.0, 0.0, 0.0, 0.0]}, "actual_quaternion: not a unit quaternion"),  # no lag
        ({"actual_quaternion": [2.0, 0.0, 0.0, 0.0]}, r"actual_quaternion: not a unit quaternion \(norm 2;"),
        ({"actual_quaternion": [math.nan, 0.0, 0.0, 1.0]}, "actual_quaternion: not a unit"),
        ({"dt": "0.001"}, "dt, nu"),  # was TypeError
        ({"dt": None}, "dt, nu"),
        ({"nu": "1"}, "dt, nu"),
    ],
)
def test_step_refuses_bad_phase_stopping_arguments_by_name(
    dmp: CartesianDMP, kwargs: dict, message: str
) -> None:
    state = dmp.start_state()
    args = {"dt": 1e-3, "nu": 1.0, **kwargs}
    for key in ("actual_position", "actual_quaternion"):
        if isinstance(args.get(key), str):
            args[key] = dmp.start_position if key == "actual_position" else dmp.start_quaternion
    before = state._buf.copy()
    with pytest.raises(PrimitiveInputError, match=message):
        dmp.step(state, args.pop("dt"), args.pop("nu"), **args)
    np.testing.assert_array_equal(state._buf, before)
    assert state.time == 0.0


def test_step_takes_gains_of_zero_and_measurements_as_lists(dmp: CartesianDMP) -> None:
    """What the checks let through steps as before: lists and arrays alike, zero gains."""
    a, b = dmp.start_state(), dmp.start_state()
    off = [dmp.start_position[0] + 0.01, dmp.start_position[1], dmp.start_position[2]]
    dmp.step(a, 1e-3, 0.8, actual_position=off, actual_quaternion=list(dmp.start_quaternion))
    dmp.step(b, 1e-3, 0.8, actual_position=np.array(off), actual_quaternion=dmp.start_quaternion)
    np.testing.assert_array_equal(a._buf, b._buf)
    c = dmp.start_state()
    dmp.step(c, 1e-3, 0.8, actual_position=off, alpha_px=0.0, alpha_pq=0.0)
    d = dmp.start_state()
    dmp.step(d, 1e-3, 0.8)
    np.testing.assert_array_equal(c._buf, d._buf)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_kernels": math.nan}, "n_kernels: expected an integer ≥ 2, got nan"),  # was ValueError, unnamed
        ({"n_kernels": math.inf}, "n_kernels: expected an integer ≥ 2, got inf"),  # was OverflowError
        ({"ridge": "0.1"}, "ridge: expected a finite value ≥ 0"),  # was TypeError
        ({"ridge": None}, "ridge: expected a finite value ≥ 0"),
        ({"alpha_z": None}, "alpha_z: expected a number"),  # was TypeError, unnamed
    ],
)
def test_fit_refuses_scalars_that_are_no_numbers_by_name(
    trajectory: tuple, kwargs: dict, message: str
) -> None:
    t, p, q = trajectory
    with pytest.raises(PrimitiveInputError, match=message):
        CartesianDMP.fit(t[:300], p[:300], q[:300], **kwargs)


@pytest.mark.parametrize("key", ["tau", "alpha_z", "beta_z", "alpha_x"])
@pytest.mark.parametrize("bad", [None, [1.0], {"a": 1}])
def test_from_dict_names_a_scalar_that_is_no_number(dmp: CartesianDMP, key: str, bad: object) -> None:
    """A skill file's null or list in place of a number: the error names the entry (it was a TypeError
    'float() argument must be a string or a real number', naming none; beta_z's null was taken for
    alpha_z / 4, the constructor's default)."""
    with pytest.raises(PrimitiveInputError, match=f"{key}: expected a number"):
        CartesianDMP.from_dict({**dmp.to_dict(), key: bad})


@pytest.mark.parametrize("key", ["start_position", "goal_quaternion", "weights"])
@pytest.mark.parametrize("bad", ["x", {"a": 1}, [[1.0, 2.0], [3.0]]])
def test_from_dict_names_an_array_that_is_no_numbers(dmp: CartesianDMP, key: str, bad: object) -> None:
    """A string, a dict or a ragged list was numpy's ValueError or TypeError ('could not convert string
    to float', 'inhomogeneous shape'), naming no argument."""
    with pytest.raises(PrimitiveInputError, match=rf"{key}.*: expected an array of numbers"):
        CartesianDMP.from_dict({**dmp.to_dict(), key: bad})


@pytest.mark.parametrize("argument", ["times", "positions", "quaternions"])
def test_fit_names_a_recording_that_is_no_numbers(trajectory: tuple, argument: str) -> None:
    t, p, q = (a[:300] for a in trajectory)
    recording = {"times": t, "positions": p, "quaternions": q, argument: [["a"]] * 300}
    with pytest.raises(PrimitiveInputError, match=f"{argument}: expected an array of numbers"):
        CartesianDMP.fit(**recording)
    with pytest.raises(PrimitiveInputError, match=f"{argument}: expected an array of numbers") as info:
        CartesianDMP.fit(**{**recording, argument: "x" * 100_000})
    assert len(str(info.value)) < 200  # numpy's message quotes the whole string: cut
