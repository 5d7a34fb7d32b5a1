"""Iterative learning control of the assembly force profile (paper Sec. IV, ref. [24]; method.md §5).

Errors of deterministic origin (a displaced casing, a different friction) repeat from trial to trial, so
the commanded pose can learn to cancel them: after trial j the wrench error on a phase grid,
``e_j(k) = W_ref(k) − W_j(k)``, corrects the commanded pose offset of the next trial,

    δp_{j+1} = Q[δp_j − γ_L R_p K_p⁻¹ R_pᵀ D(e_j)]      (and δφ likewise with R_o, K_o and the torques)

where W is the contact wrench *on the part* (as :class:`~takeapart.control.robot.Robot` reports it),
``D`` a deadband, ``Q`` a zero-phase low-pass along the phase grid and γ_L ∈ [0.3, 0.8] the gain.

Why the minus sign: method.md writes ``L = γ_L R_p K_p⁻¹ R_pᵀ`` for the wrench the robot applies. The
robot's impedance pushes with ``K (p_c − p)`` and, in contact, the environment answers with the opposite
wrench on the part, so moving the commanded pose by ``δ`` changes the measured contact force by
``−K δ``; to change it by ``e`` the pose moves by ``−K⁻¹ e``.

Everything is indexed by *phase progress* ``s = −ln(x)/α_x ∈ [0, 1]`` of the edge's DMP, not by time, so
a slowed-down or stopped trial (force monitoring) still lines up sample for sample with the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from takeapart.config import check_field_types
from takeapart.geometry import is_real

FloatArray = NDArray[np.float64]


MIN_CUTOFF = 1e-3
"""The lowest Q-filter cut-off, a fraction of Nyquist. Near 1e-9 the Butterworth filter's initial state
cannot be solved for; at 1e-3 it passes less than one cycle over a grid of up to 2000 samples (hardly more
than the mean), so nothing useful is lost below."""
MAX_ORDER = 8
"""Highest order of the Q-filter (a Butterworth filter of higher order is numerically fragile)."""
MAX_SAMPLES = 10_000
"""Most phase-grid samples per edge."""
MAX_OFFSET = 0.02
"""[m] the largest saturation ``max_offset`` may set: an offset is a correction of the path, not a new
path (the bulb's channel is 12 mm deep)."""
MAX_ROTATION_DEG = 45.0
"""[deg] the largest saturation ``max_rotation_deg`` may set."""


@dataclass(frozen=True)
class ILCConfig:
    """Parameters of the force-profile ILC (method.md §5). Defaults are the documented starting point."""

    gain: float = 0.5
    """γ_L, the learning gain; method.md: 0.3-0.8. Above 1 a trial over-corrects."""
    cutoff: float = 0.08
    """Cut-off of the Q-filter as a fraction of the phase grid's Nyquist rate (0 < cutoff < 1)."""
    order: int = 2
    """Order of the Butterworth Q-filter (applied forward and backward: zero phase, twice the order)."""
    force_deadband: float = 0.2
    """[N] wrench errors smaller than this are not learned (measurement noise, 0.5 N sensor noise
    averages down over a phase bin)."""
    torque_deadband: float = 0.01
    """[N·m] the torque counterpart of ``force_deadband``."""
    samples: int = 200
    """Phase-grid samples per edge."""
    max_offset: float = 0.003
    """[m] saturation of the learned position offset (a safety bound, well above the clearances)."""
    max_rotation_deg: float = 3.0
    """[deg] saturation of the learned orientation offset."""

    @property
    def max_rotation(self) -> float:
        """[rad] ``max_rotation_deg``: the saturation of the orientation offset, a rotation vector."""
        return math.radians(self.max_rotation_deg)

    def __post_init__(self) -> None:
        check_field_types(self)
        if not 0.0 < self.gain <= 1.0:
            raise ValueError(f"gain = {self.gain}: expected 0 < gain ≤ 1 (method.md: 0.3-0.8)")
        if not MIN_CUTOFF <= self.cutoff < 1.0:  # below, the filter's initial state is singular
            raise ValueError(
                f"cutoff = {self.cutoff}: expected {MIN_CUTOFF:g} ≤ cutoff < 1 (fraction of Nyquist)"
            )
        if not 1 <= self.order <= MAX_ORDER:
            raise ValueError(f"order = {self.order}: expected from 1 to {MAX_ORDER}")
        if not 8 * self.order + 2 <= self.samples <= MAX_SAMPLES:
            raise ValueError(f"samples = {self.samples}: expected from {8 * self.order + 2} to {MAX_SAMPLES}")
        for name in ("force_deadband", "torque_deadband", "max_offset", "max_rotation_deg"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} = {getattr(self, name)}: expected a non-negative number")
        if self.max_offset > MAX_OFFSET:
            raise ValueError(f"max_offset = {self.max_offset}: expected at most {MAX_OFFSET:g} m")
        if self.max_rotation_deg > MAX_ROTATION_DEG:
            raise ValueError(
                f"max_rotation_deg = {self.max_rotation_deg}: expected at most {MAX_ROTATION_DEG:g}"
            )


def progress_grid(samples: int) -> FloatArray:
    """(samples,) phase progress at the centres of ``samples`` equal bins of [0, 1]."""
    return (np.arange(samples) + 0.5) / samples


def bin_by_progress(progress: npt.ArrayLike, values: npt.ArrayLike, samples: int) -> FloatArray:
    """Average samples over equal bins of phase progress; empty bins between reached ones are
    interpolated, bins beyond the reached range (an edge abandoned part-way) are NaN: never measured.

    Args:
        progress: (T,) phase progress of each sample, in [0, 1] (clipped).
        values: (T, d) the signal.
        samples: number of bins.

    Returns:
        (samples, d) the binned signal.
    """
    s = np.clip(np.asarray(progress, dtype=float), 0.0, 1.0)
    v = np.asarray(values, dtype=float)
    if v.ndim != 2 or v.shape[0] != s.shape[0] or s.ndim != 1:
        raise ValueError(f"progress (T,) and values (T, d) expected, got {s.shape} and {v.shape}")
    if s.size == 0:
        raise ValueError("no samples to bin")
    idx = np.minimum((s * samples).astype(int), samples - 1)
    counts = np.bincount(idx, minlength=samples).astype(float)
    out = np.empty((samples, v.shape[1]))
    for j in range(v.shape[1]):
        out[:, j] = np.bincount(idx, weights=v[:, j], minlength=samples)
    filled = counts > 0
    out[filled] /= counts[filled, None]
    if not filled.all():
        grid = progress_grid(samples)
        reached = np.flatnonzero(filled)
        gap = ~filled
        gap[: reached[0]] = False
        gap[reached[-1] + 1 :] = False
        for j in range(v.shape[1]):
            out[gap, j] = np.interp(grid[gap], grid[filled], out[filled, j])
        out[: reached[0]] = np.nan
        out[reached[-1] + 1 :] = np.nan
    return out


def deadband(error: npt.ArrayLike, width: float) -> FloatArray:
    """Shrink each row vector of ``error`` (n, 3) by ``width`` in norm; rows shorter than it become 0."""
    e = np.asarray(error, dtype=float)
    norm = np.linalg.norm(e, axis=-1, keepdims=True)
    scale = np.where(norm > width, 1.0 - width / np.maximum(norm, 1e-300), 0.0)
    return e * scale


def q_filter(signal: npt.ArrayLike, cutoff: float, order: int) -> FloatArray:
    """Zero-phase Butterworth low-pass along axis 0 of (n, d) ``signal`` (the ILC's Q)."""
    x = np.asarray(signal, dtype=float)
    sos = butter(order, cutoff, output="sos")
    return np.asarray(sosfiltfilt(sos, x, axis=0, padtype="even"))


def compliance_times(frames: npt.ArrayLike, stiffness: npt.ArrayLike, error: npt.ArrayLike) -> FloatArray:
    """R K⁻¹ Rᵀ e for every grid sample: the displacement a compliant axis yields under ``e``.

    Args:
        frames: (n, 3, 3) stiffness frames R (columns = axes) per sample.
        stiffness: (n, 3) or (3,) stiffness along those axes.
        error: (n, 3) wrench error.
    """
    r = np.asarray(frames, dtype=float)
    k = np.broadcast_to(np.asarray(stiffness, dtype=float), (r.shape[0], 3))
    local = np.einsum("nji,nj->ni", r, np.asarray(error, dtype=float)) / k
    return np.einsum("nij,nj->ni", r, local)


def _checked(value: npt.ArrayLike, name: str, *shapes: tuple[int, ...], positive: bool = False) -> FloatArray:
    """``value`` as a float array of one of ``shapes`` (−1: any size ≥ 1), finite (and > 0 if
    ``positive``); else an :class:`~takeapart.errors.InputError` naming ``name``."""
    from takeapart.errors import InputError

    expected = " or ".join(str([d if d >= 0 else "n" for d in s]).replace("'", "") for s in shapes)
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":
            raise TypeError
        a = raw.astype(float, copy=False)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a {expected} array of real numbers") from None
    fits = (
        len(a.shape) == len(s) and all(d == w or (w < 0 and d > 0) for d, w in zip(a.shape, s, strict=True))
        for s in shapes
    )
    if not any(fits):
        raise InputError(f"{name}: shape {list(a.shape)}, expected {expected}")
    if not np.isfinite(a).all():
        raise InputError(f"{name}: expected finite numbers (a NaN spreads over the whole correction)")
    if positive and not (a > 0.0).all():
        raise InputError(f"{name}: expected values > 0, got a smallest of {float(a.min()):g}")
    return a


def ilc_update(
    offset: npt.ArrayLike,
    error: npt.ArrayLike,
    frames: npt.ArrayLike,
    stiffness: npt.ArrayLike,
    *,
    gain: float,
    deadband_width: float,
    cutoff: float,
    order: int,
    limit: float,
) -> FloatArray:
    """One ILC cycle on a phase grid: δ_{j+1} = Q[δ_j − γ_L R K⁻¹ Rᵀ D(e_j)], saturated at ``limit``.

    Args:
        offset: (n, 3) current pose offset δ_j (metres, or a rotation vector in radians).
        error: (n, 3) wrench error e_j = W_ref − W_j on the part (N or N·m).
        frames: (n, 3, 3) stiffness frames R_p (or R_o) on the grid.
        stiffness: (n, 3) or (3,) stiffness along the frame axes (N/m or N·m/rad), or one number for
            all.
    Returns:
        (n, 3) the next offset δ_{j+1}.

    Raises:
        InputError: an argument of another shape than these (``n`` the offset's), not finite, or a
            stiffness not > 0; ``gain``, ``deadband_width`` or ``limit`` not a finite number ≥ 0 (a
            negative deadband amplified the small errors, a negative limit flipped the offset); the
            message names it.
    """
    from takeapart.errors import InputError

    for name, value in (("gain", gain), ("deadband_width", deadband_width), ("limit", limit)):
        if not (is_real(value) and math.isfinite(value) and value >= 0.0):
            raise InputError(f"{name} = {value!r}: expected a finite number ≥ 0")
    delta = _checked(offset, "offset", (-1, 3))
    n = delta.shape[0]
    error = _checked(error, "error", (n, 3))
    frames = _checked(frames, "frames", (n, 3, 3))
    stiffness = _checked(stiffness, "stiffness", (n, 3), (3,), (), positive=True)
    step = compliance_times(frames, stiffness, deadband(error, deadband_width))
    return saturate(q_filter(delta - gain * step, cutoff, order), limit)


def saturate(offset: npt.ArrayLike, limit: float) -> FloatArray:
    """Scale each row vector of ``offset`` (n, 3) whose norm passes ``limit`` back to it (the ILC's
    saturation)."""
    a = np.asarray(offset, dtype=float)
    norm = np.linalg.norm(a, axis=1, keepdims=True)
    out: FloatArray = a * np.minimum(1.0, limit / np.maximum(norm, 1e-300))
    return out


@dataclass
class EdgeCorrection:
    """The learned offsets of one edge on its phase grid (the state of :class:`ForceILC`)."""

    position: FloatArray
    """(n, 3) δp [m] in the object frame."""
    rotation: FloatArray
    """(n, 3) δφ [rad], a rotation vector in the object frame: q_c = exp(½ δφ) ∗ q_DMP."""

    def at(self, progress: float) -> tuple[FloatArray, FloatArray]:
        """The offsets at phase progress ``progress`` (linear interpolation on the grid)."""
        n = self.position.shape[0]
        u = min(max(progress * n - 0.5, 0.0), n - 1.0)
        i = min(int(u), n - 2) if n > 1 else 0
        w = u - i if n > 1 else 0.0
        j = min(i + 1, n - 1)
        return (
            (1 - w) * self.position[i] + w * self.position[j],
            (1 - w) * self.rotation[i] + w * self.rotation[j],
        )


@dataclass
class ForceILC:
    """Force-profile ILC over the edges of an assembly (one :class:`EdgeCorrection` per edge)."""

    config: ILCConfig = field(default_factory=ILCConfig)
    edges: list[EdgeCorrection] = field(default_factory=list)
    cycles: int = 0
    """ILC cycles learned so far."""

    @classmethod
    def zeros(cls, n_edges: int, config: ILCConfig | None = None) -> ForceILC:
        """No correction yet for ``n_edges`` edges."""
        cfg = config or ILCConfig()
        n = cfg.samples
        return cls(cfg, [EdgeCorrection(np.zeros((n, 3)), np.zeros((n, 3))) for _ in range(n_edges)])

    def update(
        self,
        edge: int,
        force_error: npt.ArrayLike,
        torque_error: npt.ArrayLike,
        frames_position: npt.ArrayLike,
        frames_orientation: npt.ArrayLike,
        stiffness: npt.ArrayLike,
    ) -> None:
        """Learn from one trial of ``edge``: errors (n, 3) and frames (n, 3, 3) on the grid, stiffness
        (n, 6) or (6,) along the frames' axes (translation then rotation).

        Raises:
            InputError: an edge that is not one of :attr:`edges`; an argument of another shape (``n``
                the stored grid's), not finite (an edge's unreached bins must be given as 0, not NaN),
                or a stiffness not > 0; the message names it.
        """
        from takeapart.errors import InputError

        whole = isinstance(edge, int | np.integer) and not isinstance(edge, bool)
        if not (whole and 0 <= edge < len(self.edges)):
            raise InputError(f"edge = {edge!r}: expected an index from 0 to {len(self.edges) - 1}")
        cfg = self.config
        corr = self.edges[edge]
        n = corr.position.shape[0]
        force_error = _checked(force_error, "force_error", (n, 3))
        torque_error = _checked(torque_error, "torque_error", (n, 3))
        frames_position = _checked(frames_position, "frames_position", (n, 3, 3))
        frames_orientation = _checked(frames_orientation, "frames_orientation", (n, 3, 3))
        k = _checked(stiffness, "stiffness", (n, 6), (6,), positive=True)
        corr.position = ilc_update(
            corr.position,
            force_error,
            frames_position,
            k[..., :3],
            gain=cfg.gain,
            deadband_width=cfg.force_deadband,
            cutoff=cfg.cutoff,
            order=cfg.order,
            limit=cfg.max_offset,
        )
        corr.rotation = ilc_update(
            corr.rotation,
            torque_error,
            frames_orientation,
            k[..., 3:],
            gain=cfg.gain,
            deadband_width=cfg.torque_deadband,
            cutoff=cfg.cutoff,
            order=cfg.order,
            limit=cfg.max_rotation,
        )

    def with_config(self, config: ILCConfig) -> ForceILC:
        """The same correction learned on under ``config``: a user's new gain, filter or saturation for
        a stored correction. An offset beyond the new saturation is scaled back to it, as the update
        saturates it (norm per sample).

        Raises:
            InputError: ``config.samples`` is not the stored grid's (the correction cannot be kept).
        """
        from takeapart.errors import InputError

        if self.edges and config.samples != self.config.samples:
            raise InputError(
                f"samples = {config.samples}: the stored ILC correction has {self.config.samples} "
                "samples per edge; give that, or start from a skill without a correction "
                "(the one 'learn' wrote)"
            )
        edges = [
            EdgeCorrection(saturate(e.position, config.max_offset), saturate(e.rotation, config.max_rotation))
            for e in self.edges
        ]
        return ForceILC(config, edges, self.cycles)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the skill file (exact round trip with :meth:`from_dict`)."""
        return {
            "config": {f: getattr(self.config, f) for f in self.config.__dataclass_fields__},
            "cycles": self.cycles,
            "position": np.stack([e.position for e in self.edges]) if self.edges else np.zeros((0, 0, 3)),
            "rotation": np.stack([e.rotation for e in self.edges]) if self.edges else np.zeros((0, 0, 3)),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ForceILC:
        """Inverse of :meth:`to_dict`; raises :class:`~takeapart.errors.InputError` naming the bad key."""
        from takeapart.config import MAX_SEED, dataclass_from_mapping, shortened
        from takeapart.errors import InputError

        keys = ("config", "cycles", "position", "rotation")
        if not isinstance(data, dict):
            raise InputError(f"expected a mapping of {', '.join(keys)}; got {type(data).__name__}")
        unknown = sorted(str(k) for k in data if k not in keys)
        missing = [k for k in keys if k not in data]
        if unknown or missing:
            what = f"unknown key {unknown[0]!r}" if unknown else f"missing key {missing[0]!r}"
            raise InputError(f"{what}; expected the keys {', '.join(keys)}")
        cfg = dataclass_from_mapping(ILCConfig, data["config"], where="config:")
        cycles = data["cycles"]
        if isinstance(cycles, bool) or not isinstance(cycles, int) or not 0 <= cycles <= MAX_SEED:
            # bounded as every integer of a task file: a number of hundreds of digits was read, and the
            # next cycle's file then held one its reader refuses
            raise InputError(
                f"cycles = {shortened(cycles)}: expected a non-negative integer of at most 2**64 - 1"
            )
        arrays = []
        limits = {
            "position": (cfg.max_offset, "m (config.max_offset)"),
            "rotation": (cfg.max_rotation, "rad (config.max_rotation_deg)"),
        }
        for name in ("position", "rotation"):
            try:
                raw = np.asarray(data[name])
                if raw.dtype.kind not in "iuf":
                    raise TypeError
                a = raw.astype(float)
            except (TypeError, ValueError):
                raise InputError(f"{name}: expected an (edges, samples, 3) array of real numbers") from None
            if a.ndim != 3 or a.shape[2] != 3 or (a.shape[0] and a.shape[1] != cfg.samples):
                raise InputError(
                    f"{name}: shape {list(a.shape)}, expected [edges, {cfg.samples}, 3] (config.samples)"
                )
            if not np.isfinite(a).all():
                raise InputError(f"{name}: expected finite numbers")
            most, unit = limits[name]
            largest = float(np.abs(a).max(initial=0.0))  # (a norm of 1e300s would overflow)
            if largest <= most:
                largest = float(np.linalg.norm(a, axis=-1).max(initial=0.0))
            if largest > most * (1.0 + 1e-9):  # the update saturates there: a larger one was not learned
                raise InputError(f"{name}: a correction of {largest:.3g}; expected at most {most:.3g} {unit}")
            arrays.append(a)
        pos, rot = arrays
        if pos.shape != rot.shape:
            raise InputError(f"position {list(pos.shape)} and rotation {list(rot.shape)}: expected one shape")
        edges = [EdgeCorrection(pos[i].copy(), rot[i].copy()) for i in range(pos.shape[0])]
        return cls(cfg, edges, cycles)
