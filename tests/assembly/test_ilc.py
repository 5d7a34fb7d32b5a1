"""Properties of the force-profile ILC (method.md §5) on a quasi-static compliant contact."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from takeapart.assembly.ilc import (
    ForceILC,
    ILCConfig,
    bin_by_progress,
    compliance_times,
    deadband,
    ilc_update,
    progress_grid,
    q_filter,
)


def _contact_force(offset: np.ndarray, bias: np.ndarray, k: float) -> np.ndarray:
    """Contact force on the part when the commanded pose is shifted by ``offset`` against a rigid
    constraint: the robot's spring K presses, the environment answers with the opposite force."""
    return bias - k * offset


def test_ilc_converges_on_a_compliant_contact() -> None:
    n = 200
    grid = progress_grid(n)
    k = np.array([1500.0, 400.0, 400.0])
    frames = np.repeat(np.eye(3)[None], n, axis=0)
    # A deterministic error: a bump of contact force along the path (e.g. a displaced casing).
    bias = np.stack([4.0 * np.exp(-(((grid - 0.5) / 0.1) ** 2)), 1.5 * np.sin(np.pi * grid), 0 * grid], 1)
    reference = np.zeros((n, 3))
    offset = np.zeros((n, 3))
    rms = []
    for _ in range(6):
        force = bias - k * offset
        error = reference - force
        rms.append(float(np.sqrt(np.mean(np.sum(error**2, axis=1)))))
        offset = ilc_update(
            offset, error, frames, k, gain=0.5, deadband_width=0.05, cutoff=0.1, order=2, limit=0.01
        )
    assert all(b < a for a, b in itertools.pairwise(rms)), rms
    assert rms[5] < 0.1 * rms[0]


def test_sign_moves_force_toward_reference() -> None:
    # One cycle on a single axis: a positive force error must make the next contact force larger.
    n = 50
    frames = np.repeat(np.eye(3)[None], n, axis=0)
    bias = np.zeros((n, 3))
    error = np.tile([2.0, 0.0, 0.0], (n, 1))
    offset = ilc_update(
        np.zeros((n, 3)), error, frames, 1000.0, gain=0.5, deadband_width=0.0, cutoff=0.5, order=1, limit=1.0
    )
    force = _contact_force(offset, bias, 1000.0)
    assert np.allclose(force[:, 0], 1.0, atol=1e-6)


def test_rotated_frame_uses_axis_stiffness() -> None:
    angle = np.deg2rad(30.0)
    r = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    k = np.array([1000.0, 100.0, 100.0])
    e_along_t = r[:, 0] * 10.0
    e_across = r[:, 1] * 10.0
    d_t = compliance_times(r[None], k, e_along_t[None])[0]
    d_n = compliance_times(r[None], k, e_across[None])[0]
    assert np.allclose(d_t, r[:, 0] * 0.01)
    assert np.allclose(d_n, r[:, 1] * 0.1)


def test_deadband_and_saturation() -> None:
    e = np.array([[0.1, 0.0, 0.0], [3.0, 4.0, 0.0]])
    out = deadband(e, 0.5)
    assert np.allclose(out[0], 0.0)
    assert np.isclose(np.linalg.norm(out[1]), 4.5)
    n = 40
    frames = np.repeat(np.eye(3)[None], n, axis=0)
    big = np.tile([1e4, 0.0, 0.0], (n, 1))
    offset = ilc_update(
        np.zeros((n, 3)), big, frames, 100.0, gain=0.5, deadband_width=0.0, cutoff=0.5, order=1, limit=0.002
    )
    assert np.all(np.linalg.norm(offset, axis=1) <= 0.002 + 1e-12)
    # saturated, not zeroed: the whole limit, against the error (a force on the part along +x is met by
    # moving the set point along -x)
    np.testing.assert_allclose(np.linalg.norm(offset, axis=1), 0.002, rtol=1e-9)
    assert np.all(offset[:, 0] < 0.0)
    # saturated after the Q-filter: a step of error, which a second-order filter overshoots (by 4 % had
    # it been saturated first), still never leaves the limit (a constant error cannot tell the two apart)
    step = np.where(np.arange(n)[:, None] < n // 2, big, 0.0)
    offset = ilc_update(
        np.zeros((n, 3)), step, frames, 100.0, gain=0.5, deadband_width=0.0, cutoff=0.2, order=2, limit=0.002
    )
    assert np.linalg.norm(offset, axis=1).max() <= 0.002 + 1e-12
    assert np.linalg.norm(offset, axis=1).max() > 0.0019


def test_bin_by_progress_averages_and_fills_gaps() -> None:
    s = np.array([0.01, 0.02, 0.95, 0.97])
    v = np.array([[1.0], [3.0], [10.0], [20.0]])
    out = bin_by_progress(s, v, 10)
    assert out[0, 0] == pytest.approx(2.0)
    assert out[9, 0] == pytest.approx(15.0)
    # interpolated across the empty bins, linearly between the centres 0.05 (2.0) and 0.95 (15.0)
    for j in range(1, 9):
        centre = (j + 0.5) / 10
        assert out[j, 0] == pytest.approx(2.0 + (centre - 0.05) / (0.95 - 0.05) * (15.0 - 2.0), rel=1e-12)
    assert out[5, 0] == pytest.approx(9.2222222222222, rel=1e-12)


def test_bin_by_progress_leaves_the_unreached_part_of_an_edge_unmeasured() -> None:
    # An assembly that gave up at s = 0.42 (reverse motion: s falls from 1) measured nothing below it.
    s = np.linspace(1.0, 0.42, 50)
    v = np.full((50, 1), 17.0)
    out = bin_by_progress(s, v, 10)
    assert np.isnan(out[:4]).all()
    assert np.isfinite(out[4:]).all()


def test_round_trip_and_interpolation() -> None:
    config = ILCConfig(
        gain=0.7, cutoff=0.15, order=1, force_deadband=0.3, torque_deadband=0.02, samples=50, max_offset=0.002
    )
    ilc = ForceILC.zeros(2, config)
    rng = np.random.default_rng(0)
    frames = np.repeat(np.eye(3)[None], 50, axis=0)
    ilc.update(
        0, rng.normal(size=(50, 3)), rng.normal(size=(50, 3)) * 0.1, frames, frames, [1e3] * 3 + [20] * 3
    )
    ilc.cycles = 1
    back = ForceILC.from_dict(ilc.to_dict())
    assert back.cycles == 1
    assert back.config == config  # every setting, not the defaults
    for a, b in zip(ilc.edges, back.edges, strict=True):
        assert np.array_equal(a.position, b.position)
        assert np.array_equal(a.rotation, b.rotation)
    p, _ = back.edges[0].at(0.5)
    grid = progress_grid(50)
    assert np.allclose(p, [np.interp(0.5, grid, back.edges[0].position[:, j]) for j in range(3)])


@pytest.mark.parametrize(
    "kwargs",
    [{"gain": 0.0}, {"gain": 1.5}, {"cutoff": 1.0}, {"order": 0}, {"samples": 4}, {"max_offset": -1}],
)
def test_config_refuses_impossible_values(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        ILCConfig(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: 5, "expected a mapping of config, cycles, position, rotation; got int"),
        (lambda d: {**d, "foo": 1}, "unknown key 'foo'"),
        (lambda d: {k: v for k, v in d.items() if k != "cycles"}, "missing key 'cycles'"),
        (lambda d: {**d, "cycles": True}, "cycles = true: expected a non-negative integer"),  # as JSON has it
        (lambda d: {**d, "config": 5}, "config: must be a mapping, got int"),
        (lambda d: {**d, "config": {"gain": float("nan")}}, "config: gain = nan: expected a finite number"),
        (
            lambda d: {**d, "position": "abc"},
            "position: expected an (edges, samples, 3) array of real numbers",
        ),
        (
            lambda d: {**d, "position": np.zeros((2, 50, 3), dtype=complex)},
            "position: expected an (edges, samples, 3) array of real numbers",
        ),
        (  # beyond the saturation: it was not learned (a 1e300 m offset drove the part at 10 kN)
            lambda d: {**d, "position": np.full((2, 50, 3), 1e300)},
            "position: a correction of 1e+300; expected at most 0.003 m (config.max_offset)",
        ),
        (
            lambda d: {**d, "rotation": np.full((2, 50, 3), 0.04)},  # each axis within, the norm not
            "rotation: a correction of 0.0693; expected at most 0.0524 rad (config.max_rotation_deg)",
        ),
        (
            lambda d: {**d, "rotation": np.zeros((2, 7, 3))},
            "rotation: shape [2, 7, 3], expected [edges, 50, 3]",
        ),
        (lambda d: {**d, "rotation": np.zeros((1, 50, 3))}, "position [2, 50, 3] and rotation [1, 50, 3]"),
        (lambda d: {**d, "position": np.full((2, 50, 3), np.inf)}, "position: expected finite numbers"),
    ],
)
def test_from_dict_refuses_bad_data_naming_the_key(change, message: str) -> None:  # type: ignore[no-untyped-def]
    from takeapart.errors import InputError

    good = ForceILC.zeros(2, ILCConfig(samples=50)).to_dict()
    with pytest.raises(InputError) as exc:
        ForceILC.from_dict(change(good))
    assert message in str(exc.value)


def test_a_stored_correction_is_kept_under_new_settings_and_saturated_to_them() -> None:
    """``with_config``: a user's new [ilc] settings for a skill's stored correction. Offsets within the
    new saturation are kept as they are, longer ones are scaled back to it (norm per sample, as the
    update saturates), and the cycles learned so far are kept."""
    rng = np.random.default_rng(3)
    old = ForceILC.zeros(2, ILCConfig(samples=50, max_offset=0.003, max_rotation_deg=3.0))
    for e in old.edges:
        e.position = rng.uniform(-0.0017, 0.0017, (50, 3))  # norms up to 2.9 mm
        e.rotation = rng.uniform(-0.03, 0.03, (50, 3))  # up to 2.98°
    old.cycles = 4
    new = old.with_config(ILCConfig(samples=50, gain=0.3, max_offset=0.002, max_rotation_deg=8.0))
    assert new.config.gain == 0.3
    assert new.cycles == 4
    assert old.config.max_offset == 0.003  # the original is not changed
    for before, after in zip(old.edges, new.edges, strict=True):
        norm = np.linalg.norm(before.position, axis=1)
        inside = norm <= 0.002
        assert inside.any()
        assert not inside.all()
        np.testing.assert_array_equal(after.position[inside], before.position[inside])
        np.testing.assert_allclose(np.linalg.norm(after.position[~inside], axis=1), 0.002)
        direction = before.position[~inside] / norm[~inside, None]
        np.testing.assert_allclose(after.position[~inside], 0.002 * direction)
        np.testing.assert_array_equal(after.rotation, before.rotation)  # within 8°: kept
    # the new correction is a valid stored one under its settings
    again = ForceILC.from_dict(new.to_dict())
    np.testing.assert_array_equal(again.edges[1].position, new.edges[1].position)
    # a smaller rotation saturation, in degrees, cuts the turns (radians) to it
    cut = old.with_config(ILCConfig(samples=50, max_rotation_deg=1.0))
    for before, after in zip(old.edges, cut.edges, strict=True):
        norm = np.linalg.norm(before.rotation, axis=1)
        inside = norm <= np.deg2rad(1.0)
        assert inside.any()
        assert not inside.all()
        np.testing.assert_array_equal(after.rotation[inside], before.rotation[inside])
        np.testing.assert_allclose(np.linalg.norm(after.rotation[~inside], axis=1), np.deg2rad(1.0))


def test_new_settings_on_another_phase_grid_than_the_stored_correction_are_refused() -> None:
    from takeapart.errors import InputError

    old = ForceILC.zeros(2, ILCConfig(samples=50))
    with pytest.raises(InputError, match=r"samples = 100: the stored ILC correction has 50 samples per edge"):
        old.with_config(ILCConfig(samples=100))
    # without a stored correction any grid will do
    assert ForceILC.zeros(0, ILCConfig(samples=50)).with_config(ILCConfig(samples=100)).config.samples == 100


def _ilc_arguments(n: int = 200) -> dict[str, np.ndarray]:
    frames = np.repeat(np.eye(3)[None], n, axis=0)
    error = np.tile([1.0, 0.0, 0.0], (n, 1))
    return {
        "force_error": error,
        "torque_error": 0.1 * error,
        "frames_position": frames,
        "frames_orientation": frames,
        "stiffness": np.array([1500.0, 400.0, 400.0, 30.0, 30.0, 30.0]),
    }


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"force_error": np.ones((1, 3))}, r"force_error: shape \[1, 3\], expected \[200, 3\]"),
        ({"force_error": np.zeros((199, 3))}, "force_error: shape"),
        ({"torque_error": np.zeros((200, 2))}, "torque_error: shape"),
        ({"frames_position": np.zeros((200, 3))}, r"frames_position: shape \[200, 3\], expected \[200, 3, 3"),
        ({"frames_orientation": np.eye(3)}, "frames_orientation: shape"),
        ({"stiffness": np.ones(3)}, r"stiffness: shape \[3\], expected \[200, 6\] or \[6\]"),
        ({"stiffness": np.zeros(6)}, "stiffness: expected values > 0"),
        ({"stiffness": -np.ones((200, 6))}, "stiffness: expected values > 0"),
        ({"stiffness": np.array(["a"] * 6)}, "stiffness: expected a"),
        ({"torque_error": np.where(np.arange(200)[:, None] == 7, np.nan, np.zeros(3))}, "torque_error: "),
        ({"frames_position": np.full((200, 3, 3), np.inf)}, "frames_position: expected finite"),
    ],
)
def test_update_refuses_bad_arguments_naming_them(change: dict, message: str) -> None:
    from takeapart.errors import InputError

    ilc = ForceILC.zeros(2)
    with pytest.raises(InputError, match=message):
        ilc.update(0, **{**_ilc_arguments(), **change})
    assert not ilc.edges[0].position.any()  # nothing learned
    assert not ilc.edges[0].rotation.any()


def test_update_refuses_an_edge_it_does_not_hold() -> None:
    from takeapart.errors import InputError

    for edge in (2, -1, True, 0.5):
        with pytest.raises(InputError, match="edge = "):
            ForceILC.zeros(2).update(edge, **_ilc_arguments())  # type: ignore[arg-type]


def test_update_learns_as_before_from_valid_arguments() -> None:
    """The checks change nothing of a valid update: the same numbers as ilc_update on the raw inputs."""
    args = _ilc_arguments()
    k = np.tile(args["stiffness"], (200, 1))
    for stiffness in (args["stiffness"], k, k.tolist()):
        ilc = ForceILC.zeros(1)
        ilc.update(0, **{**args, "stiffness": stiffness})
        cfg = ilc.config
        expected = ilc_update(
            np.zeros((200, 3)),
            args["force_error"],
            args["frames_position"],
            args["stiffness"][:3],
            gain=cfg.gain,
            deadband_width=cfg.force_deadband,
            cutoff=cfg.cutoff,
            order=cfg.order,
            limit=cfg.max_offset,
        )
        np.testing.assert_array_equal(ilc.edges[0].position, expected)
        assert ilc.edges[0].position[:, 0].min() < 0.0
        # ... and the rotation from the torques, with the torque settings (0.1 N·m is below the force
        # deadband, 0.2, but above the torque one, 0.01)
        expected = ilc_update(
            np.zeros((200, 3)),
            args["torque_error"],
            args["frames_orientation"],
            args["stiffness"][3:],
            gain=cfg.gain,
            deadband_width=cfg.torque_deadband,
            cutoff=cfg.cutoff,
            order=cfg.order,
            limit=cfg.max_rotation,
        )
        np.testing.assert_array_equal(ilc.edges[0].rotation, expected)
        assert ilc.edges[0].rotation[:, 0].min() < 0.0


def test_update_saturates_the_rotation_at_max_rotation_deg() -> None:
    """A torque error far beyond the stiffness turns the set point by max_rotation_deg (radians), not by
    the translation's max_offset."""
    cfg = ILCConfig(max_offset=0.003, max_rotation_deg=3.0)
    ilc = ForceILC.zeros(1, cfg)
    args = _ilc_arguments()
    ilc.update(0, **{**args, "torque_error": 100.0 * args["force_error"]})  # 100 N·m over 30 N·m/rad
    np.testing.assert_allclose(np.linalg.norm(ilc.edges[0].rotation, axis=1), math.radians(3.0), rtol=1e-9)
    assert np.linalg.norm(ilc.edges[0].position, axis=1).max() <= cfg.max_offset + 1e-15


def test_ilc_update_refuses_bad_arguments_naming_them() -> None:
    from takeapart.errors import InputError

    n = 50
    good = {
        "offset": np.zeros((n, 3)),
        "error": np.ones((n, 3)),
        "frames": np.repeat(np.eye(3)[None], n, axis=0),
        "stiffness": np.array([1.0, 2.0, 3.0]),
    }
    settings = {"gain": 0.5, "deadband_width": 0.1, "cutoff": 0.1, "order": 2, "limit": 1.0}
    for name, bad in (
        ("offset", np.zeros((n, 2))),
        ("error", np.ones((1, 3))),  # was broadcast over the grid
        ("error", np.where(np.arange(n)[:, None] == 3, np.nan, 1.0) + np.zeros(3)),  # was spread everywhere
        ("frames", np.eye(3)),
        ("stiffness", np.array([1.0, 0.0, 3.0])),
        ("stiffness", np.ones((n, 6))),
        ("stiffness", -1.0),
    ):
        with pytest.raises(InputError, match=f"{name}: "):
            ilc_update(**{**good, name: bad}, **settings)  # type: ignore[arg-type]
    # a negative deadband amplified the small errors, a negative limit flipped the offset's sign
    for name, bad in (("deadband_width", -0.5), ("limit", -1.0), ("gain", math.nan), ("limit", "1")):
        with pytest.raises(InputError, match=rf"^{name} = {bad!r}: expected a finite number ≥ 0$"):
            ilc_update(**good, **{**settings, name: bad})  # type: ignore[arg-type]
    assert np.isfinite(ilc_update(**good, **settings)).all()  # type: ignore[arg-type]


@pytest.mark.parametrize("at", [0, 100, 199])
def test_the_q_filter_damps_a_one_sample_spike_at_the_grid_s_ends_as_in_its_middle(at: int) -> None:
    # A force spike in the last bin (a pin meeting a rim as the edge ends) must not pass into the
    # correction unfiltered: mirrored ("even") padding damps it at either end as mid-grid (to 0.09 of
    # it); odd padding, which extends the ramp into it, passed 0.96 of an end spike on.
    cfg = ILCConfig()
    spike = np.zeros((cfg.samples, 3))
    spike[at] = 1.0
    out = q_filter(spike, cfg.cutoff, cfg.order)
    assert np.abs(out).max() < 0.1
    assert out[at, 0] == pytest.approx(np.abs(out[:, 0]).max())  # no shift: zero phase
