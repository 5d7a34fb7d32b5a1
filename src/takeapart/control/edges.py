"""What an explored edge leaves behind: its primitives and raw samples, stored and validated.

A :class:`RecordedEdge` is the action of the upper level once the lower level has explored it (paper
Sec. II: "actions are given as Cartesian space DMPs ... together with captured forces and torques, which
are encoded as RBFs"): the disassembly DMP and its reverse, the phase signals of t_p, t_o, force and
torque, and what the two ends looked like. :mod:`takeapart.control.explorer` makes them; a skill file
(:mod:`takeapart.skill`) stores them as plain data and loads them back through
:meth:`RecordedEdge.from_dict`, which names any missing, unknown or malformed entry.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from takeapart.control.compliance import AXES
from takeapart.errors import InputError
from takeapart.geometry import Pose, is_real
from takeapart.learning.protocol import StateKind
from takeapart.primitives.dmp import CartesianDMP, default_n_kernels, stable_step_ratio
from takeapart.primitives.rbf import PhaseSignal

__all__ = ["SIGNALS", "Direction", "EdgeSamples", "RecordedEdge", "is_direction", "iter_edges"]

FloatArray = NDArray[np.float64]

Direction = tuple[float, ...]
"""A unit vector in the scaled searched subspace, one component per searched DOF (in task order)."""


@dataclass(frozen=True)
class EdgeSamples:
    """The raw record of an explored edge at the control period (only the following, not the pulses)."""

    times: FloatArray
    """(T,) s from the edge's start, pulses excluded."""
    positions: FloatArray
    """(T, 3)."""
    quaternions: FloatArray
    """(T, 4), wxyz."""
    tangents_p: FloatArray
    """(T, 3) translational part of the scaled tangent (t_p, Eq. 4)."""
    tangents_o: FloatArray
    """(T, 3) rotational part of the scaled tangent (t_o, Eq. 9)."""
    forces: FloatArray
    """(T, 3) measured contact force [N]."""
    torques: FloatArray
    """(T, 3) measured contact torque [N·m]."""

    def to_dict(self) -> dict[str, Any]:
        """Arrays by name."""
        return {f.name: np.array(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EdgeSamples:
        """Inverse of :meth:`to_dict`."""
        return cls(**{f.name: np.asarray(d[f.name], dtype=np.float64) for f in fields(cls)})


SIGNALS = ("t_p", "t_o", "force", "torque")
"""Names of an edge's phase signals (Sec. III: tangents, captured forces and torques)."""


@dataclass(frozen=True, eq=False)
class RecordedEdge:
    """An explored edge: the action's primitive (Sec. II: "actions are given as Cartesian space DMPs ...
    together with captured forces and torques, which are encoded as RBFs").

    ``dmp`` runs the disassembly motion from ``origin`` to ``arrival``; ``reverse_dmp`` (ref. [23]) runs
    it back, and is what assembly executes. ``signals`` holds :data:`SIGNALS` on ``dmp``'s phase; a
    reverse execution evaluates them at the mapped phase (:func:`~takeapart.primitives.dmp.reverse_phase`).
    Compared by identity (an edge is a recorded event).
    """

    search: tuple[str, ...]
    """The searched DOFs the edge was explored in (the components of ``direction``)."""
    direction: Direction
    """The admissible direction the exploration started in."""
    origin: Pose
    arrival: Pose
    origin_kind: StateKind
    arrival_kind: StateKind
    origin_directions: tuple[Direction, ...]
    arrival_directions: tuple[Direction, ...]
    """What the lower level reported at the two ends (a decision's way back included)."""
    dmp: CartesianDMP
    reverse_dmp: CartesianDMP
    signals: dict[str, PhaseSignal]
    duration: float
    """Recorded motion time [s] (= the DMP's τ)."""
    bends: int
    """Bends followed on the way (not states)."""
    peak_force: float
    peak_torque: float
    """Largest contact wrench magnitudes while exploring."""
    samples: EdgeSamples | None = None

    @property
    def is_free_end(self) -> bool:
        """Whether the edge ends at the target (its last part is a free-space motion, Sec. IV)."""
        return self.arrival_kind is StateKind.TARGET

    def to_dict(self) -> dict[str, Any]:
        """Plain data with numpy arrays (a skill file stores the arrays apart)."""
        return {
            "search": list(self.search),
            "direction": list(self.direction),
            "origin": self.origin.to_list(),
            "arrival": self.arrival.to_list(),
            "origin_kind": self.origin_kind.value,
            "arrival_kind": self.arrival_kind.value,
            "origin_directions": [list(d) for d in self.origin_directions],
            "arrival_directions": [list(d) for d in self.arrival_directions],
            "dmp": self.dmp.to_dict(),
            "reverse_dmp": self.reverse_dmp.to_dict(),
            "signals": {name: s.to_dict() for name, s in self.signals.items()},
            "duration": self.duration,
            "bends": self.bends,
            "peak_force": self.peak_force,
            "peak_torque": self.peak_torque,
            "samples": None if self.samples is None else self.samples.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RecordedEdge:
        """Inverse of :meth:`to_dict`; raises :class:`InputError` naming a missing, unknown or bad entry
        and what was expected there (a skill file's loader adds the file and the graph entry)."""
        if not isinstance(d, Mapping):
            raise InputError(f"edge: expected a mapping of entries, got {type(d).__name__}")
        names = {f.name for f in fields(cls)}
        missing = [f.name for f in fields(cls) if f.name not in d and f.name != "samples"]
        if missing:
            raise InputError(f"edge: missing entry {missing[0]!r}")
        unknown = sorted(str(k) for k in d if k not in names)
        if unknown:
            raise InputError(f"edge: unknown entry {unknown[0]!r}; expected only {', '.join(sorted(names))}")
        search = _edge_search(d["search"])
        k = len(search)
        samples = d.get("samples")
        dmp = _edge_dmp(d["dmp"], "dmp")
        reverse_dmp = _edge_dmp(d["reverse_dmp"], "reverse_dmp")
        if not (math.isclose(reverse_dmp.tau, dmp.tau, rel_tol=1e-9) and reverse_dmp.alpha_x == dmp.alpha_x):
            raise InputError(
                f"edge: entry 'reverse_dmp': tau = {reverse_dmp.tau:g} s, alpha_x = {reverse_dmp.alpha_x:g}; "
                f"expected the dmp's ({dmp.tau:g} s, {dmp.alpha_x:g}): the reverse of the same motion, whose "
                "phase maps onto the dmp's by x_f x_r = exp(-alpha_x)"
            )
        duration = _edge_duration(d["duration"])
        if not math.isclose(duration, dmp.tau, rel_tol=1e-9):
            raise InputError(
                f"edge: entry 'duration' = {duration:g} s: expected the recorded motion time, the dmp's tau "
                f"({dmp.tau:g} s)"
            )
        return cls(
            search=search,
            direction=_edge_direction(d["direction"], k, "'direction'"),
            origin=_edge_pose(d["origin"], "origin"),
            arrival=_edge_pose(d["arrival"], "arrival"),
            origin_kind=_edge_kind(d["origin_kind"], "origin_kind"),
            arrival_kind=_edge_kind(d["arrival_kind"], "arrival_kind"),
            origin_directions=_edge_directions(d["origin_directions"], k, "origin_directions"),
            arrival_directions=_edge_directions(d["arrival_directions"], k, "arrival_directions"),
            dmp=dmp,
            reverse_dmp=reverse_dmp,
            signals=_edge_signals(d["signals"]),
            duration=duration,
            bends=_edge_count(d["bends"], "bends"),
            peak_force=_edge_number(d["peak_force"], "peak_force"),
            peak_torque=_edge_number(d["peak_torque"], "peak_torque"),
            samples=None if samples is None else _edge_samples(samples),
        )


# -- validation of a stored edge (RecordedEdge.from_dict) -------------------------------------------

MIN_EDGE_TIME = 0.01
"""[s] the shortest an edge can last (ten control periods; explored ones last a second or more)."""
CONTROL_PERIOD = 1e-3
"""[s] the control period a stored edge must be executable at (the Panda's 1 kHz, as the simulation's)."""
MAX_EDGE_TIME = 3600.0
"""[s] the longest an edge can last: the bound of the explorer's ``edge_time_limit``, and of a stored
edge's primitives (executing one takes up to ``time_factor`` times as long)."""
MAX_SIGNAL_WEIGHT = 1e6
"""A phase signal's weight larger than this in magnitude is corrupt: the signals are unit tangents and
wrenches of at most the safety limits (tens of N)."""
MAX_KERNEL_WIDTH = 1e12
"""A kernel width h larger than this is corrupt: h = Δc⁻² is ~1e10 for the closest kernels of an hour."""


def _shown(value: Any) -> str:
    """A bad value for a message, cut short (a stored array may be long)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _edge_search(value: Any) -> tuple[str, ...]:
    expected = f"expected a non-empty list of distinct DOFs among {' '.join(AXES)}"
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray) or len(value) == 0:
        raise InputError(f"edge: entry 'search' = {_shown(value)}: {expected}")
    items = list(value)
    if not all(isinstance(a, str) and a in AXES for a in items) or len(set(items)) != len(items):
        raise InputError(f"edge: entry 'search' = {_shown(value)}: {expected}")
    return tuple(items)


def _numbers(value: Any, label: str, expected: str) -> list[float]:
    """The finite numbers of a flat list (or 1-D array) ``value``; InputError naming the entry ``label``."""
    flat = isinstance(value, np.ndarray) and value.ndim == 1
    if not (flat or (isinstance(value, Sequence) and not isinstance(value, str | bytes))):
        raise InputError(f"edge: entry {label} = {_shown(value)}: {expected}")
    items = list(value)
    if not all(is_real(x) and math.isfinite(float(x)) for x in items):
        raise InputError(f"edge: entry {label} = {_shown(value)}: {expected}")
    return [float(x) for x in items]


def is_direction(value: Any, k: int | None = None) -> bool:
    """Whether ``value`` is a :data:`Direction`: a flat list of finite real numbers (``k`` of them if
    given) of unit length."""
    flat = isinstance(value, np.ndarray) and value.ndim == 1
    if not (flat or (isinstance(value, Sequence) and not isinstance(value, str | bytes))):
        return False
    items = list(value)
    if not items or not all(is_real(x) and math.isfinite(float(x)) for x in items):
        return False
    norm = math.hypot(*(float(x) for x in items))  # no overflow: 1e300 squared would raise
    return (k is None or len(items) == k) and math.isclose(norm, 1.0, abs_tol=1e-6)


def _edge_direction(value: Any, k: int, label: str) -> Direction:
    if not is_direction(value, k):
        expected = f"expected a unit vector of {k} finite numbers (one per searched DOF)"
        raise InputError(f"edge: entry {label} = {_shown(value)}: {expected}")
    return tuple(float(x) for x in value)


def _edge_directions(value: Any, k: int, name: str) -> tuple[Direction, ...]:
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence | np.ndarray):
        raise InputError(
            f"edge: entry {name!r} = {_shown(value)}: expected a list of unit vectors of {k} numbers"
        )
    return tuple(_edge_direction(v, k, f"{name!r}[{i}]") for i, v in enumerate(value))


def _edge_pose(value: Any, name: str) -> Pose:
    expected = "expected 7 finite numbers x y z qw qx qy qz with a unit quaternion"
    v = _numbers(value, repr(name), expected)
    try:
        return Pose.from_list(v)
    except InputError:
        raise InputError(f"edge: entry {name!r} = {_shown(value)}: {expected}") from None


def _edge_kind(value: Any, name: str) -> StateKind:
    kinds = [k.value for k in StateKind]
    if not isinstance(value, str) or value not in kinds:
        raise InputError(f"edge: entry {name!r} = {_shown(value)}: expected one of {', '.join(kinds)}")
    return StateKind(value)


def _edge_number(value: Any, name: str, positive: bool = False) -> float:
    ok = is_real(value) and math.isfinite(float(value)) and (float(value) > 0 if positive else value >= 0)
    if not ok:
        expected = "a finite positive number" if positive else "a finite number ≥ 0"
        raise InputError(f"edge: entry {name!r} = {_shown(value)}: expected {expected}")
    return float(value)


def _edge_count(value: Any, name: str) -> int:
    if not (isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_) and value >= 0):
        raise InputError(f"edge: entry {name!r} = {_shown(value)}: expected an integer ≥ 0")
    return int(value)


def _edge_dmp(value: Any, name: str) -> CartesianDMP:
    try:
        dmp = CartesianDMP.from_dict(value)
    except KeyError as exc:
        raise InputError(f"edge: entry {name!r}: missing key {exc.args[0]!r}") from None
    except (TypeError, ValueError, AttributeError, IndexError) as exc:  # PrimitiveInputError included
        raise InputError(f"edge: entry {name!r}: {exc}") from None
    if not MIN_EDGE_TIME <= dmp.tau <= MAX_EDGE_TIME:
        raise InputError(
            f"edge: entry {name!r}: tau = {dmp.tau:g} s; expected an explored edge's duration, "
            f"{MIN_EDGE_TIME:g} to {MAX_EDGE_TIME:g} s"
        )
    ratio = stable_step_ratio(dmp.alpha_z, dmp.beta_z)
    if not ratio > 0:  # beta_z / alpha_z beyond the floats (alpha_z = 5e-324): it divided by zero
        raise InputError(
            f"edge: entry {name!r}: alpha_z = {dmp.alpha_z:g} with beta_z = {dmp.beta_z:g}: expected "
            "gains whose ratio is a finite number"
        )
    shortest = dmp.alpha_z * CONTROL_PERIOD / ratio
    if dmp.tau <= shortest:
        raise InputError(
            f"edge: entry {name!r}: tau = {dmp.tau:g} s with alpha_z = {dmp.alpha_z:g}: expected a primitive "
            f"that can be stepped at the {CONTROL_PERIOD * 1e3:g} ms control period (alpha_z * "
            f"{CONTROL_PERIOD:g} s / tau below {ratio:.4g}: tau above {shortest:.3g} s)"
        )
    most = max(100, 4 * default_n_kernels(dmp.tau))
    if dmp.n_kernels > most:
        raise InputError(
            f"edge: entry {name!r}: {dmp.n_kernels} kernels for {dmp.tau:g} s; expected at most {most} "
            f"(the explorer fits {default_n_kernels(dmp.tau)})"
        )
    return dmp


def _edge_duration(value: Any) -> float:
    duration = _edge_number(value, "duration", positive=True)
    if duration > MAX_EDGE_TIME:
        raise InputError(f"edge: entry 'duration' = {duration:g} s: expected at most {MAX_EDGE_TIME:g} s")
    return duration


def _edge_signals(value: Any) -> dict[str, PhaseSignal]:
    expected = f"expected a mapping of the phase signals {', '.join(SIGNALS)}"
    if not isinstance(value, Mapping):
        raise InputError(f"edge: entry 'signals' = {_shown(value)}: {expected}")
    if set(value) != set(SIGNALS):
        raise InputError(f"edge: entry 'signals' has {', '.join(map(str, value)) or 'none'}: {expected}")
    out: dict[str, PhaseSignal] = {}
    for name in SIGNALS:
        try:
            signal = PhaseSignal.from_dict(value[name])
        except KeyError as exc:
            raise InputError(f"edge: entry 'signals'[{name!r}]: missing key {exc.args[0]!r}") from None
        except (TypeError, ValueError, AttributeError, IndexError) as exc:
            raise InputError(f"edge: entry 'signals'[{name!r}]: {exc}") from None
        if signal.dim != 3:
            raise InputError(
                f"edge: entry 'signals'[{name!r}]: a signal of {signal.dim} components, expected 3"
            )
        w = float(np.max(np.abs(signal.weights))) if signal.weights.size else 0.0
        if w > MAX_SIGNAL_WEIGHT:
            raise InputError(
                f"edge: entry 'signals'[{name!r}]: weights reach {w:.3g}; expected at most "
                f"{MAX_SIGNAL_WEIGHT:.0e} (a corrupt primitive)"
            )
        c, h = signal.centers, signal.widths
        if not (np.all((c > 0.0) & (c <= 1.0)) and np.all((h > 0.0) & (h <= MAX_KERNEL_WIDTH))):
            raise InputError(
                f"edge: entry 'signals'[{name!r}]: expected kernel centres in (0, 1] (phases) and "
                f"widths in (0, {MAX_KERNEL_WIDTH:.0e}] (a corrupt primitive)"
            )
        out[name] = signal
    return out


def _edge_samples(value: Any) -> EdgeSamples:
    columns = {"times": 0, "positions": 3, "quaternions": 4}
    columns.update({name: 3 for name in ("tangents_p", "tangents_o", "forces", "torques")})
    if not isinstance(value, Mapping):
        raise InputError(f"edge: entry 'samples' = {_shown(value)}: expected null or a mapping of arrays")
    arrays: dict[str, FloatArray] = {}
    for name, width in columns.items():
        shape = "(T,)" if width == 0 else f"(T, {width})"
        if name not in value:
            raise InputError(f"edge: entry 'samples': missing array {name!r}")
        try:
            a = np.asarray(value[name], dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(f"edge: entry 'samples'[{name!r}]: expected numbers of shape {shape}") from None
        rows = len(arrays["times"]) if arrays else (a.shape[0] if a.ndim >= 1 else -1)
        good = a.shape == ((rows,) if width == 0 else (rows, width)) and bool(np.all(np.isfinite(a)))
        if not good:
            raise InputError(
                f"edge: entry 'samples'[{name!r}]: shape {list(a.shape)}, expected finite numbers of shape "
                f"{shape} with T = {rows} (the length of 'times')"
            )
        arrays[name] = a
    return EdgeSamples(**arrays)


def iter_edges(graph_states: Sequence[Any]) -> Iterator[RecordedEdge]:
    """Every explored edge of a learned graph (``DisassemblyGraph.states``), in discovery order."""
    for state in graph_states:
        for action in state.actions:
            if isinstance(action.edge, RecordedEdge):
                yield action.edge
