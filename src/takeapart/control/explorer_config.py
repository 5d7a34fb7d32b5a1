"""The compliant explorer's settings (method.md §4): :class:`ExplorerConfig`, a task file's ``[explorer]``.

Every field has the method's default, or one tuned on the simulated Panda where the docstring says so,
and is validated on construction (a bad value is refused naming the field and what was expected).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from takeapart.config import check_field_types
from takeapart.control.edges import MAX_EDGE_TIME

__all__ = [
    "MAX_DELTAS",
    "MAX_FILTER_GAIN",
    "MAX_LENGTH",
    "MAX_PROBES",
    "MAX_ROT_STIFFNESS",
    "MAX_SHORT_TIME",
    "MAX_STIFFNESS",
    "MIN_MOVE_THRESHOLD",
    "MIN_TURN_THRESHOLD_DEG",
    "ExplorerConfig",
]


@dataclass(frozen=True)
class ExplorerConfig:
    """Tunable defaults of the explorer (method.md §4); the ``[explorer]`` table of a task file.

    Lengths are in m, angles in degrees, times in (simulated) s. Where a value is given for translations
    and rotations, a mixed motion uses the mixture weighted by the squared components of its scaled
    tangent.
    """

    # -- probing (Sec. III: "a random force in a random direction") -----------------------------------
    probe_force: float = 3.0
    """f₀ [N]: magnitude of a probing / test force pulse."""
    probe_torque: float = 0.3
    """m₀ [N·m]: magnitude of a probing / test torque pulse."""
    probe_stiffness: float = 500.0
    """k_low [N/m]: stiffness in the searched translations while probing (f₀/k_low ≈ 3δ)."""
    probe_rot_stiffness: float = 2.0
    """k_low [N·m/rad]: stiffness in the searched rotations while probing (m₀/k ≈ 3δ_r)."""
    move_threshold: float = 0.002
    """δ [m]: a probe that moves the part further than this found an admissible direction."""
    turn_threshold_deg: float = 3.0
    """δ_r [deg]: the rotational counterpart of δ."""
    probe_count: int = 8
    """M: directions probed at a state in a search of two or more DOFs (a 1-DOF search probes ±; one
    of 3 DOFs at least :data:`~takeapart.control.probing.MIN_PROBES_3D`, 14, so that every direction
    lies within 42° of a probe; one of k ≥ 4 DOFs at least 2k: ± each axis of a random frame,
    :func:`~takeapart.control.probing.probe_directions`)."""
    probe_angle_deg: float = 45.0
    """A probe counts only if its displacement lies within this angle of the pulse direction."""
    probe_duration: float | None = None
    """Longest pulse [s]; a pulse ends early once the part moved 1.5 δ. None (a task file leaves it
    out): the robot's own (``Robot.probe_duration``: 0.6 s on the simulated Panda, whose rotation about
    the tool axis moved 0.32 δ_r in 0.15 s and 1.31 δ_r in 0.6 s under the default probe; 0.15 s,
    method.md's value, on the point mass and on a robot that gives none)."""
    probe_min_duration: float = 0.1
    """Shortest pulse [s] before a stalled pulse may end (long enough for a slow axis to start)."""
    return_duration: float = 0.5
    """Longest wait [s] for the part to spring back after a pulse."""
    cluster_angle_deg: float = 40.0
    """Successful probes closer than this are one admissible direction."""
    separation_angle_deg: float = 50.0
    """Two admissible directions closer than this are one (the weaker supported is dropped)."""
    back_angle_deg: float = 50.0
    """A direction within this angle of the reversed incoming tangent is the way back (dropped)."""
    retrace_length: float = 3.0
    """A probe is the way back when it ends on the last this many δ (δ_r) of the path just travelled
    (within ``retrace_tolerance``), whatever its angle to the arrival's tangent."""
    retrace_tolerance: float = 0.5
    """... within this many δ (δ_r) of that path. A way on ends at least δ from where the part stopped
    (the path's end), so half of that; a pin that cut a corner still ends its probe back in the corner
    within ~0.45 δ of the path."""
    line_length: float = 8.0
    """With ``centre_on_openings``: the incoming line is fitted to the path from this many δ (δ_r)
    back to ``retrace_length`` before its end."""
    confirm_distance: float = 2.0
    """A way of a would-be decision must let the part follow it this many δ (δ_r), or it is a pocket
    (the corner a pin cut at a bend, about 1.2 δ deep), not a way on."""
    target_fraction: float = 0.75
    """Target (motion unconstrained): at least this fraction of the probes that do not point back
    succeeded ..."""
    target_force: float = 1.0
    """... and the contact force at rest is below this [N] (torque below a tenth of it, in N·m)."""
    wrench_filter_time: float = 0.0
    """[s] Time constant of a first-order low-pass of the measured wrench used for "at rest with
    near-zero contact" (the target, and free space while following); 0: the raw wrench, for a sensor
    as quiet as the simulation's default. A noisy sensor needs it: with 1 N (0.05 N·m) of white noise
    per axis the raw force alone is ~1.6 N, above ``target_force``, no target is ever quiet, and the
    bulb went on out into free space, where every probe passes for a way (16-44 decisions). The safety
    limits always see the raw wrench."""
    target_probe_angle_deg: float = 45.0
    """For the target a probe counts as free only if the part moved within this angle of the push (the
    default is that of ``probe_angle_deg``, and it may not be wider: a free probe is one that counts). In
    free space nothing deflects it; at a T junction met from its stem the diagonal probes slide along the
    arms, ~45° off."""
    target_back_angle_deg: float = 50.0
    """Probes within this angle of the way back need not be free for the target (the default is that of
    ``back_angle_deg``). Just out of an opening into free space the wall the part came through is still
    close behind it, so probes that point back and sideways are blocked by its outer face; with 90 only
    the probes of the forward half-plane count, and ``target_fraction = 1`` then asks for free motion in
    every one of them, which a junction's side wall always stops (a wider back cone with a fraction
    below 1 lets a T junction, free in both arms and along the diagonals between them, pass)."""

    # -- stiffness (Eqs. 12-13) -----------------------------------------------------------------------
    hold_stiffness: float = 3000.0
    """[N/m] of the translations that are not searched (held at the start pose)."""
    hold_rot_stiffness: float = 40.0
    """[N·m/rad] of the rotations that are not searched."""
    follow_stiffness: float = 2000.0
    """k_t [N/m] along the tangent while following (and executing an edge)."""
    follow_rot_stiffness: float = 10.0
    """k_t [N·m/rad] about the rotational tangent."""
    lateral_stiffness: float = 200.0
    """[N/m] across the tangent, inside the searched subspace: compliant, the walls guide."""
    lateral_rot_stiffness: float = 1.0
    """[N·m/rad] across the rotational tangent."""
    damping_ratio: float = 1.0
    """ζ of the commands' damping (critically damped, Sec. III): D_i = 2ζ√(k_i λ_i) on the simulated Panda,
    with its inertia λ_i along each axis (``ImpedanceCommand.damping_ratio``)."""

    # -- following ------------------------------------------------------------------------------------
    follow_speed: float = 0.02
    """Speed [m/s] at which the set point leads along a translational tangent."""
    follow_speed_deg: float = 20.0
    """Speed [deg/s] along a rotational tangent."""
    follow_force: float = 5.0
    """Largest push along the tangent [N]: the lead is at most follow_force / k_t."""
    follow_torque: float = 0.5
    """Largest twist along the rotational tangent [N·m]."""
    filter_gain: float = 300.0
    """λ [m⁻¹] of the spatial filter of Eq. 5; rotations use the same memory in units of δ_r (Eq. 8)."""
    stop_window: float = 0.3
    """The motion has stopped when it moved less than a quarter of δ over this window [s]."""
    test_spacing: float = 0.004
    """Distance between test positions [m] along a translation. method.md §4 asks for at most a third of
    the narrowest opening a path may pass: 4 mm for openings of 12 mm or more. A task with narrower ones
    sets its own (the maze task: 1.5 mm in its 11 mm corridors); the bulb meets its 4.6 mm groove only
    while turning, at ``test_spacing_deg``."""
    test_spacing_deg: float = 0.9
    """Distance between test positions [deg] along a rotation."""
    test_both_signs: bool = True
    """Pulse +f₀ and −f₀ at each test position (False: alternate the sign, as the paper does)."""
    approach_distance: float = 0.007
    """After a test found an opening, advance this far [m] (half an opening) before probing. A 1-DOF
    search tests the held translations for free space after moving this far without contact."""
    approach_deg: float = 1.4
    """The rotational counterpart of ``approach_distance``."""
    centre_on_openings: bool = False
    """Instead of the fixed approach, go on past an opening in half test spacings while it stays open
    (``approach_distance`` is then half the widest opening: at most twice it), and probe from the
    middle of that stretch, or where the part stopped against a wall. For openings whose first test
    lies far from their centre (a maze's rounded corners let a side groove answer millimetres early)."""
    depart_distance: float = 0.015
    """No test within this distance [m] of where a motion (re)started: leave the junction first."""
    depart_deg: float = 3.5
    """The rotational counterpart of ``depart_distance``."""
    edge_time_limit: float = 60.0
    """Time budget of one explored edge [s]; beyond it the edge fails and the part returns."""
    max_bends: int = 40
    """Most bends one edge may take before it fails (guards against circling)."""
    settle_time: float = 0.3
    """Hold at the end of an executed edge [s] before the arrival is checked."""

    # -- matching (method.md §2) ----------------------------------------------------------------------
    place_tolerance: float = 0.0105
    """Two key states are the same when their positions are closer than this [m] ... method.md §2's rule
    is 0.75 × the narrowest opening; the default, 1.5 × ``approach_distance``, is that rule for openings
    of 14 mm. A task whose key states lie closer sets its own (the maze task: 10 mm, its cells 30 mm
    apart). The bulb searches z alone in translation, where only the target lies at another height."""
    place_tolerance_deg: float = 10.0
    """... and their orientations closer than this [deg]."""
    direction_tolerance_deg: float = 45.0
    """Two directions found at one state are the same action when closer than this [deg]."""

    # -- between roll-outs ------------------------------------------------------------------------------
    retrace_to_start: bool = False
    """Before each roll-out but the first, bring the part back to the start along the previous
    roll-out's own path, reversed, its loops cut (method.md §2: on a robot, "by running the traversed
    path back"): the robot's ``reset()`` is then called before the first roll-out only, and again only
    where a return fails (on a real arm, the operator puts the part back). False: every roll-out begins
    with ``reset()`` (the simulation puts the part back at once)."""

    # -- recording ------------------------------------------------------------------------------------
    sample_stride: int = 4
    """Fit the primitives on every n-th control-period sample of the recorded edge."""
    keep_samples: bool = False
    """Keep the raw samples of each edge (for pictures and analysis; the skill file grows)."""

    def __post_init__(self) -> None:
        check_field_types(self)
        if not 3 <= self.probe_count <= MAX_PROBES:  # before the positive numbers: 1 and 2 are refused too
            raise ValueError(f"probe_count = {self.probe_count}: expected from 3 to {MAX_PROBES}")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or value is None:  # None: the robot's own (probe_duration)
                continue
            if f.name in _MAY_BE_ZERO:
                if not math.isfinite(value) or value < 0:
                    raise ValueError(f"{f.name} = {value}: expected a number ≥ 0 (0: off)")
                continue
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"{f.name} = {value}: expected a positive number")
        for name in ("target_fraction",):
            if getattr(self, name) > 1.0:
                raise ValueError(f"{name} = {getattr(self, name)}: expected a fraction in (0, 1]")
        for name in (
            "probe_angle_deg",
            "cluster_angle_deg",
            "separation_angle_deg",
            "back_angle_deg",
            "target_back_angle_deg",
            "target_probe_angle_deg",
            "direction_tolerance_deg",
        ):
            if getattr(self, name) >= 180.0:
                raise ValueError(f"{name} = {getattr(self, name)}: expected an angle below 180")
        if self.target_probe_angle_deg > self.probe_angle_deg:
            raise ValueError(
                f"target_probe_angle_deg = {self.target_probe_angle_deg}: expected at most probe_angle_deg "
                f"({self.probe_angle_deg}): only a probe that counts can be free"
            )
        for names, most, unit in (
            (_STIFFNESSES, MAX_STIFFNESS, "N/m"),
            (_ROT_STIFFNESSES, MAX_ROT_STIFFNESS, "N·m/rad"),
        ):
            for name in names:
                if getattr(self, name) > most:
                    raise ValueError(
                        f"{name} = {getattr(self, name)}: expected at most {most:g} {unit} (a stiffer spring "
                        "lets one control period's contact wrench leap past the safety limits)"
                    )
        for names, most, unit in ((_LENGTHS, MAX_LENGTH, "m"), (_TURNS, MAX_TURN_DEG, "deg")):
            for name in names:
                if getattr(self, name) > most:
                    raise ValueError(
                        f"{name} = {getattr(self, name)}: expected at most {most:g} {unit} (the explorer's "
                        "distances are fractions of an opening)"
                    )
        for name in _DELTA_LENGTHS:
            if getattr(self, name) > MAX_DELTAS:
                raise ValueError(
                    f"{name} = {getattr(self, name)}: expected at most {MAX_DELTAS:g} (a length in δ, δ_r: "
                    "the defaults are 0.5-8)"
                )
        for name in _SHORT_TIMES:  # a typo here would stall a run on one probe or one stop
            if (getattr(self, name) or 0.0) > MAX_SHORT_TIME:
                raise ValueError(f"{name} = {getattr(self, name)}: expected at most {MAX_SHORT_TIME:g} s")
        for name, least, unit in (
            ("move_threshold", MIN_MOVE_THRESHOLD, "m"),
            ("turn_threshold_deg", MIN_TURN_THRESHOLD_DEG, "deg"),
        ):
            if getattr(self, name) < least:
                raise ValueError(
                    f"{name} = {getattr(self, name)}: expected at least {least:g} {unit} (δ is the unit of "
                    "the search: a smaller one measures noise, and its squares overflow)"
                )
        if self.filter_gain > MAX_FILTER_GAIN:
            raise ValueError(
                f"filter_gain = {self.filter_gain}: expected at most {MAX_FILTER_GAIN:g} m⁻¹ (a memory of "
                "10 µm; beyond, the filter's step overflows and the tangent vanishes)"
            )
        if self.edge_time_limit > MAX_EDGE_TIME:
            raise ValueError(f"edge_time_limit = {self.edge_time_limit}: expected at most {MAX_EDGE_TIME:g}")


_MAY_BE_ZERO = frozenset({"wrench_filter_time"})
"""ExplorerConfig fields for which 0 means "off"; every other number must be positive."""

_SHORT_TIMES = (
    "probe_duration",
    "probe_min_duration",
    "return_duration",
    "wrench_filter_time",
    "stop_window",
    "settle_time",
)
"""ExplorerConfig durations of one probe, stop or hold (tenths of a second by default)."""
_STIFFNESSES: tuple[str, ...] = ("probe_stiffness", "hold_stiffness", "follow_stiffness", "lateral_stiffness")
_ROT_STIFFNESSES: tuple[str, ...] = (
    "probe_rot_stiffness",
    "hold_rot_stiffness",
    "follow_rot_stiffness",
    "lateral_rot_stiffness",
)
MAX_STIFFNESS = 10_000.0
"""[N/m] the stiffest translational spring a command may have (the defaults: 200-3000)."""
MAX_ROT_STIFFNESS = 200.0
"""[N·m/rad] the stiffest rotational one (the defaults: 1-40)."""
_LENGTHS: tuple[str, ...] = (
    "move_threshold",
    "test_spacing",
    "approach_distance",
    "depart_distance",
    "place_tolerance",
)
MAX_LENGTH = 0.1
"""[m] the longest of the explorer's distances (δ, spacings, tolerances: millimetres by default)."""
_DELTA_LENGTHS: tuple[str, ...] = ("retrace_length", "retrace_tolerance", "line_length", "confirm_distance")
MAX_DELTAS = 100.0
"""The longest of the explorer's lengths counted in δ (δ_r) (the defaults: 0.5-8); 1e300 was taken."""
_TURNS: tuple[str, ...] = (
    "turn_threshold_deg",
    "test_spacing_deg",
    "approach_deg",
    "depart_deg",
    "place_tolerance_deg",
)
MAX_TURN_DEG = 90.0
"""[deg] the largest of their rotational counterparts (a few degrees by default)."""
MAX_SHORT_TIME = 10.0
"""[s] most any of :data:`_SHORT_TIMES` may be."""
MIN_MOVE_THRESHOLD = 1e-5
"""[m] the smallest δ (the default: 2 mm; the Panda repeats a pose to 0.1 mm)."""
MIN_TURN_THRESHOLD_DEG = 0.01
"""[deg] the smallest δ_r (the default: 3°)."""
MAX_FILTER_GAIN = 1e5
"""[m⁻¹] the largest λ of the tangent's spatial filter (the default: 300, a few mm of memory)."""
MAX_PROBES = 200
"""Most probes of one search (the defaults: 8 in a plane, at least 14 in three DOFs)."""
