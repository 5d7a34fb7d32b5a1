"""The learned skill: graph, Q table, greedy path and every edge's primitives, in one versioned file.

A skill is what disassembly learning leaves behind and assembly starts from (architecture.md, "The
seams"). It is one JSON file, human-inspectable: the task it was learned on (name, scene parameters,
searched DOFs, explorer and learning settings, and the assembly settings its task file gave), the graph of
key states with each explored edge's DMPs and phase signals, the Q table, the greedy disassembly path, and
the assembly's ILC correction once learned. Arrays are stored as ``{"__ndarray__": shape, "data":
[...]}``; JSON writes every float with ``repr``, which Python reads back to the same double, so a save and
a load give bit-identical arrays. A SHA-256 of the content guards against corruption; files are written
atomically.

Refused with :class:`~takeapart.errors.SkillFileError`, naming the file: a missing file, a file that is
not a skill (another JSON, binary), a truncated or corrupt one (checksum), one written by a newer
version of the format.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from takeapart import __version__
from takeapart.config import dataclass_from_mapping, is_utf8_text, shortened
from takeapart.control.edges import Direction, RecordedEdge, is_direction
from takeapart.control.explorer_config import ExplorerConfig
from takeapart.control.probing import describe_direction
from takeapart.control.robot import check_safety_limit
from takeapart.errors import InputError, SkillFileError
from takeapart.geometry import Pose
from takeapart.io import write_bytes_atomic
from takeapart.learning.graph import Codec, DisassemblyGraph
from takeapart.learning.hierarchical import MAX_Q, EpisodeStats
from takeapart.learning.protocol import StateKind
from takeapart.learning.sarsa import QTable
from takeapart.primitives import PrimitiveInputError
from takeapart.primitives.quaternion import rotation_error
from takeapart.scenes import scene_names
from takeapart.tasks import SAFETY_LIMITS, SEARCH_AXES

if TYPE_CHECKING:
    from takeapart.assembly.policy import AssemblyPolicy

FORMAT = "takeapart-skill"
"""The ``format`` field of every skill file."""
VERSION = 3
"""The newest format version this code writes and reads. Version 2 added the assembly settings of the
task (``assembly_config``, ``ilc_config``), version 3 the learning run's state (``run``, for ``takeapart
learn --resume``); an older file is read with none."""
SKILL_FILE = "skill.json"
"""The skill's file name inside a results folder (``takeapart learn --out DIR``)."""

SkillGraph = DisassemblyGraph[Pose, Direction, RecordedEdge]


def _encode_arrays(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        arr = _readable_array(obj)
        return {"__ndarray__": list(arr.shape), "dtype": str(arr.dtype), "data": arr.ravel().tolist()}
    if isinstance(obj, Mapping):
        return {str(k): _encode_arrays(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_encode_arrays(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _readable_array(a: np.ndarray) -> np.ndarray:
    """``a`` as one of the dtypes a skill file reads back (:data:`_DTYPES`): other floats widened to
    float64 and integers to int64, their values kept exactly (a float32 array was saved as such, and the
    file then refused on load); InputError for an array that has no such form."""
    kind = a.dtype.kind
    if kind == "b" or a.dtype in (np.float64, np.int64):
        return a
    if kind == "f" and a.dtype.itemsize <= 8:  # float16, float32 (a longdouble would lose digits)
        return a.astype(np.float64)
    if kind in "iu" and (a.size == 0 or int(a.max()) <= np.iinfo(np.int64).max):
        return a.astype(np.int64)
    raise InputError(
        f"an array of dtype {a.dtype} {list(a.shape)}: a skill file keeps arrays of real numbers, "
        f"integers within int64 or booleans ({', '.join(_DTYPES)})"
    )


def scene_file_digests(params: Any) -> dict[str, str]:
    """SHA-256 of every file a scene's parameters name (a maze's ``layout`` file; fields with
    ``relative_path`` metadata, not a bundled name such as ``"paper"``), by field: what the scene was
    built from, whatever the path it is found under later."""
    digests = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if not (f.metadata.get("relative_path") and isinstance(value, str)):
            continue
        if value in f.metadata.get("names", ()) or not Path(value).is_file():
            continue
        digests[f.name] = hashlib.sha256(Path(value).read_bytes()).hexdigest()
    return digests


def scene_files_problem(skill: Skill, params: Any, source: str) -> str | None:
    """The message (naming ``source``) for the first file of ``params`` (the skill's scene parameters,
    built) that no longer holds what the skill was learned on (its SHA-256 in
    ``learning.scene_files``), or None."""
    now = scene_file_digests(params)
    for name, digest in skill.learning.get("scene_files", {}).items():
        if now.get(name) != digest:
            return (
                f"{source}: [scene_params] {name} = {getattr(params, name)!r}: the file is not the one the "
                "skill was learned on (its content changed); expected the scene the skill was learned in"
            )
    return None


def plain_data(value: Any) -> Any:
    """``value`` as a skill file holds it and gives it back: tuples as lists, arrays encoded, numpy
    numbers as Python ones (for comparing settings with a skill's)."""
    return json.loads(json.dumps(_encode_arrays(value)))


_DTYPES = ("float64", "int64", "bool")
"""The array types a skill file holds (this code writes float64; the others only for plain data)."""


def _decode_arrays(obj: Any, where: str = "") -> Any:
    """``obj`` with its encoded arrays decoded; a malformed one raises a ValueError naming its place in
    ``obj`` (``dmp.weights``): numpy's own message named neither the array nor what was expected."""
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            try:
                return _decode_array(obj)
            except ValueError as exc:
                raise ValueError(f"{where or 'an array'}: {exc}") from None
        return {k: _decode_arrays(v, f"{where}.{k}" if where else str(k)) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode_arrays(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    return obj


def _decode_array(obj: Mapping[str, Any]) -> np.ndarray:
    dtype = obj.get("dtype", "float64")
    if dtype not in _DTYPES:
        raise ValueError(f"an array of dtype {dtype!r}; expected one of {', '.join(_DTYPES)}")
    if "data" not in obj:
        raise ValueError("no 'data'; expected the array's values beside its shape")
    shape, data = obj["__ndarray__"], obj["data"]
    if not isinstance(shape, list) or not all(type(n) is int and n >= 0 for n in shape):
        raise ValueError(f"shape {shape!r:.60}: expected a list of non-negative integers")
    # the values as _encode_arrays writes them: a flat list of the dtype's own kind (numpy would take
    # 0.5 for an int64 0 and -2e-4 for a bool True)
    kinds, what = {
        "float64": ((int, float), "numbers"),
        "int64": ((int,), "integers"),
        "bool": ((bool,), "true or false"),
    }[dtype]
    if not isinstance(data, list):
        raise ValueError(f"data = {shortened(data)}: expected a flat list of {what}")
    for i, v in enumerate(data):
        if not isinstance(v, kinds) or (isinstance(v, bool) and dtype != "bool"):
            raise ValueError(f"data[{i}] = {shortened(v)}: expected {what} (dtype {dtype})")
    if len(data) != math.prod(shape):
        raise ValueError(f"{len(data)} numbers for shape {shape}; expected {math.prod(shape)}")
    try:
        return np.asarray(data, dtype=dtype).reshape(shape)
    except OverflowError:  # an integer beyond int64 or a float (an ArithmeticError, not a ValueError)
        raise ValueError(f"a number beyond the range of an array of dtype {dtype}") from None


def _decode_direction(value: Any) -> Direction:
    """A state's action direction: a unit vector, as the explorer reports them and as an edge's own
    (its dimension, one per searched DOF, is checked against the skill's search in ``_check_graph``)."""
    if not is_direction(value):
        raise ValueError(f"{value!r:.60}: expected a unit vector of finite numbers, one per searched DOF")
    return tuple(float(x) for x in value)


EDGE_CODEC: Codec[Pose, Direction, RecordedEdge] = Codec(
    encode_place=lambda p: p.to_list(),
    decode_place=Pose.from_list,
    encode_direction=list,
    decode_direction=_decode_direction,
    encode_edge=lambda e: _encode_arrays(e.to_dict()),
    decode_edge=lambda d: RecordedEdge.from_dict(_decode_arrays(d)),
)
"""Plain data for a graph learned by the compliant explorer."""


def random_stream_data(rng: np.random.Generator) -> dict[str, Any]:
    """The state of a random stream (numpy's default PCG64) as plain data: its 128-bit numbers as
    decimal strings, which JSON readers of every language keep exactly."""
    state = rng.bit_generator.state
    if state.get("bit_generator") != "PCG64":
        raise InputError(
            f"a random stream of {state.get('bit_generator')!r}: expected numpy's default PCG64 "
            "(np.random.default_rng)"
        )
    inner = state["state"]
    return {
        "bit_generator": "PCG64",
        "state": str(inner["state"]),
        "inc": str(inner["inc"]),
        "has_uint32": int(state["has_uint32"]),
        "uinteger": str(state["uinteger"]),
    }


def restore_random_stream(rng: np.random.Generator, data: Any, where: str = "random stream") -> None:
    """Set ``rng`` (a PCG64 generator) to the state of :func:`random_stream_data`; InputError naming
    ``where`` if ``data`` is not one."""
    keys = ("bit_generator", "state", "inc", "has_uint32", "uinteger")
    if not isinstance(data, Mapping) or sorted(data) != sorted(keys) or data["bit_generator"] != "PCG64":
        raise InputError(f"{where}: {data!r:.80}, expected a PCG64 state with keys {', '.join(keys)}")
    texts = [data[k] for k in ("state", "inc", "uinteger")]
    flag = data["has_uint32"]
    if not all(isinstance(t, str) and t.isascii() and t.isdigit() for t in texts) or not (
        type(flag) is int and flag in (0, 1)
    ):
        raise InputError(
            f"{where}: expected state, inc, uinteger as strings of decimal digits and has_uint32 0 or 1"
        )
    # at most 39 digits (2**128 - 1) before int(), which refuses thousands of them with a ValueError;
    # uinteger is the spare 32-bit half of a draw, which numpy refuses above with an OverflowError
    numbers = {k: int(data[k]) if len(data[k]) <= 39 else 2**128 for k in ("state", "inc", "uinteger")}
    if (
        not all(0 <= v < 2**128 for v in numbers.values())
        or numbers["uinteger"] >= 2**32
        or numbers["inc"] % 2 == 0
    ):
        raise InputError(
            f"{where}: expected 128-bit numbers, a 32-bit uinteger and an odd increment (a PCG64 state)"
        )
    rng.bit_generator.state = {
        "bit_generator": "PCG64",
        "state": {"state": numbers["state"], "inc": numbers["inc"]},
        "has_uint32": int(data["has_uint32"]),
        "uinteger": numbers["uinteger"],
    }


RANDOM_STREAMS = ("learner", "explorer", "robot")
"""The random streams of a learning run: the learner's ε-greedy choices, the explorer's probe
directions and the robot's sensor noise (None for a robot that has no ``noise_rng``)."""


@dataclass(frozen=True)
class RunState:
    """Where the learning run of a skill stood after its last roll-out: with the skill's graph and Q
    table, all it takes to go on learning exactly as the run would have gone on (``takeapart learn
    --resume``: three roll-outs and then three more give the skill of six at once)."""

    roll_outs: tuple[EpisodeStats, ...]
    """Every roll-out so far, the first first."""
    greedy_path_lengths: tuple[int, ...]
    """The greedy path's steps after each roll-out (-1: not to the target)."""
    shortest_path_lengths: tuple[int, ...]
    """A shortest path's steps in the graph known after each roll-out (-1: no target known)."""
    explorer: dict[str, Any]
    """The explorer's tallies and filter (:meth:`~takeapart.control.explorer.CompliantExplorer.
    run_state`)."""
    random_streams: dict[str, dict[str, Any] | None]
    """The state of each of :data:`RANDOM_STREAMS` (:func:`random_stream_data`)."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "roll_outs": [st.to_dict() for st in self.roll_outs],
            "greedy_path_lengths": list(self.greedy_path_lengths),
            "shortest_path_lengths": list(self.shortest_path_lengths),
            "explorer": dict(self.explorer),
            "random_streams": dict(self.random_streams),
        }

    @classmethod
    def from_dict(cls, data: Any) -> RunState:
        """Inverse of :meth:`to_dict`; InputError naming the entry (``entry 'run': ...``)."""
        from takeapart.control.explorer import check_run_state

        where = "entry 'run'"
        keys = ("roll_outs", "greedy_path_lengths", "shortest_path_lengths", "explorer", "random_streams")
        if not isinstance(data, Mapping) or sorted(data) != sorted(keys):
            got = sorted(data) if isinstance(data, Mapping) else type(data).__name__
            raise InputError(f"{where}: {got}, expected a mapping with keys {', '.join(keys)}")
        roll_outs = data["roll_outs"]
        if not isinstance(roll_outs, list) or not roll_outs:
            raise InputError(f"{where}.roll_outs: expected a list of the run's roll-outs")
        stats = tuple(EpisodeStats.from_dict(d, f"{where}.roll_outs[{i}]") for i, d in enumerate(roll_outs))
        lengths = []
        for name in ("greedy_path_lengths", "shortest_path_lengths"):
            value = data[name]
            ok = isinstance(value, list) and all(
                isinstance(v, int) and not isinstance(v, bool) and v >= -1 for v in value
            )
            if not ok or len(value) != len(stats):
                raise InputError(f"{where}.{name}: expected {len(stats)} integers >= -1, one per roll-out")
            lengths.append(tuple(value))
        try:
            check_run_state(data["explorer"])
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
        streams = data["random_streams"]
        if not isinstance(streams, Mapping) or sorted(streams) != sorted(RANDOM_STREAMS):
            raise InputError(f"{where}.random_streams: expected the keys {', '.join(RANDOM_STREAMS)}")
        for name in RANDOM_STREAMS:  # each checked by setting a scratch generator to it
            if streams[name] is not None or name != "robot":
                scratch = np.random.default_rng()
                restore_random_stream(scratch, streams[name], f"{where}.random_streams.{name}")
        return cls(stats, lengths[0], lengths[1], dict(data["explorer"]), dict(streams))


@dataclass(frozen=True)
class Skill:
    """A learned disassembly (and, once assembled, its ILC correction)."""

    task: str
    """Name of the task it was learned on (bundled name or file stem)."""
    scene: str
    """The scene's name in the registry (:mod:`takeapart.scenes`): "bulb", "maze" or one's own."""
    scene_params: dict[str, Any]
    """The scene's parameters as plain data (the ``[scene]`` table, after validation)."""
    search: tuple[str, ...]
    """The searched DOFs."""
    explorer: ExplorerConfig
    """The explorer settings the edges were recorded with (their compliance is replayed in assembly)."""
    graph: SkillGraph = field(repr=False)
    q: QTable = field(repr=False)
    greedy_path: tuple[tuple[int, int], ...] | None
    """``(state, action)`` pairs of the greedy disassembly from the start to the target; None if the
    greedy policy does not (yet) disassemble."""
    learning: dict[str, Any] = field(default_factory=dict)
    """The learning settings and run facts (seed, episodes), for provenance."""
    ilc: dict[str, Any] | None = None
    """The assembly's learned ILC correction (:meth:`~takeapart.assembly.ilc.ForceILC.to_dict`)."""
    assembly_config: dict[str, Any] = field(default_factory=dict)
    """The ``[assembly]`` keys of the task file it was learned on (``ExecutionConfig``; the safety
    limits are in ``learning``): what its assemblies change from the defaults."""
    ilc_config: dict[str, Any] = field(default_factory=dict)
    """The ``[ilc]`` keys of that task file (``ILCConfig``): the settings of its first ILC correction,
    changed from the defaults (a stored correction keeps its own)."""
    run: RunState | None = field(default=None, repr=False)
    """The learning run's state after its last roll-out, to go on learning from (None in a skill of
    format 2 or older, and in one that was assembled: its ILC correction belongs to this graph)."""

    def greedy_edges(self) -> list[RecordedEdge]:
        """The edges of the greedy disassembly path, start → target.

        Raises:
            InputError: the skill never learned to disassemble (no greedy path to the target).
        """
        if not self.greedy_path:
            raise InputError(
                f"skill of task {self.task!r}: the greedy policy does not reach the target "
                "(the disassembly was never learned); run more episodes of 'takeapart learn'"
            )
        edges = []
        for s, a in self.greedy_path:
            edge = self.graph.states[s].actions[a].edge
            if edge is None:
                raise InputError(f"skill of task {self.task!r}: state {s} action {a} has no recorded edge")
            edges.append(edge)
        return edges

    def home_directions(self) -> tuple[Direction, ...]:
        """The admissible directions of the start state, the assembled one, as the explorer found them
        (dropped ones too: a probe finds them, even if their motion failed)."""
        return tuple(a.direction for a in self.graph.states[0].actions if a.direction is not None)

    def assembly_policy(self, samples: int = 200) -> AssemblyPolicy:
        """The greedy disassembly reversed (:func:`~takeapart.assembly.policy.assembly_policy`), with the
        assembled state's directions for recognising it; raises :class:`InputError` as ``greedy_edges``."""
        from takeapart.assembly.policy import assembly_policy

        return assembly_policy(
            self.greedy_edges(), self.explorer, samples=samples, home=self.home_directions()
        )

    def with_ilc(self, ilc: dict[str, Any]) -> Skill:
        """A copy holding the ILC correction ``ilc``, without the run state: the correction belongs to
        this greedy path, which learning on could change."""
        return dataclasses.replace(self, ilc=ilc, run=None)

    def to_dict(self) -> dict[str, Any]:
        """The file's content (without format header and checksum)."""
        return {
            "task": self.task,
            "scene": self.scene,
            "scene_params": _encode_arrays(self.scene_params),
            "search": list(self.search),
            "explorer": dataclasses.asdict(self.explorer),
            "learning": _encode_arrays(self.learning),
            "graph": self.graph.to_dict(EDGE_CODEC),
            "q": self.q.to_dict(),
            "greedy_path": None if self.greedy_path is None else [list(p) for p in self.greedy_path],
            "ilc": None if self.ilc is None else _encode_arrays(self.ilc),
            "assembly_config": dict(self.assembly_config),
            "ilc_config": dict(self.ilc_config),
            "states": {kind.value: sum(s.kind is kind for s in self.graph.states) for kind in StateKind},
            "run": None if self.run is None else self.run.to_dict(),
        }

    @classmethod
    def from_dict(cls, body: Mapping[str, Any]) -> Skill:
        """Inverse of :meth:`to_dict`; raises :class:`InputError` naming the bad entry (``entry 'scene':
        ...``; :func:`load_skill` adds the file)."""
        if not isinstance(body, Mapping):
            raise InputError(f"expected a mapping of entries, got {type(body).__name__}")
        task = _entry(body, "task")
        if not isinstance(task, str) or not task or not is_utf8_text(task):  # "\ud800": show crashed
            raise InputError(f"entry 'task' = {task!r}: expected the name of a task")
        scene = _entry(body, "scene")
        if not isinstance(scene, str) or scene not in scene_names():
            raise InputError(f"entry 'scene' = {scene!r}: expected one of {', '.join(scene_names())}")
        scene_params = _decoded(_entry(body, "scene_params"), "scene_params")
        if not isinstance(scene_params, Mapping):
            raise InputError(f"entry 'scene_params': expected a mapping, got {type(scene_params).__name__}")
        search = _search(_entry(body, "search"))
        explorer = dataclass_from_mapping(ExplorerConfig, _entry(body, "explorer"), where="entry 'explorer':")
        learning = _learning(_decoded(body.get("learning", {}), "learning"))
        _check_scene_file_names(scene, learning)
        ilc = _ilc(body.get("ilc"))
        assembly_config, ilc_config = _assembly_settings(body)
        try:
            graph: SkillGraph = DisassemblyGraph.from_dict(_entry(body, "graph"), EDGE_CODEC)
        except InputError:
            raise
        except KeyError as exc:
            raise InputError(f"entry 'graph': missing key {exc.args[0]!r} in an edge") from None
        except (TypeError, ValueError, AttributeError, PrimitiveInputError) as exc:
            raise InputError(f"entry 'graph': {exc}") from None
        q = QTable.from_dict(_entry(body, "q"))
        run = None if body.get("run") is None else RunState.from_dict(body["run"])
        if run is not None:
            _check_run(run, learning, len(graph))
        greedy = _greedy_path(_entry(body, "greedy_path"))
        if len(q) != len(graph):
            raise InputError("the Q table does not match the graph")
        _check_graph(graph, q, search)
        counts = {kind.value: sum(s.kind is kind for s in graph.states) for kind in StateKind}
        if "states" in body and body["states"] != counts:
            raise InputError(
                f"entry 'states' = {body['states']!r:.80}: expected the graph's states by kind, {counts}"
            )
        if greedy is not None:
            _check_greedy_path(graph, greedy)
        return cls(
            task=task,
            scene=scene,
            scene_params=dict(scene_params),
            search=search,
            explorer=explorer,
            graph=graph,
            q=q,
            greedy_path=greedy,
            learning=learning,
            ilc=ilc,
            assembly_config=assembly_config,
            ilc_config=ilc_config,
            run=run,
        )


REACH = 2.0
"""[m] Farther from the fixed part than this, a pose of a skill is corrupt: the Panda reaches 0.855 m."""
MAX_FORCING_WEIGHT = 1e9
"""A DMP forcing weight larger than this in magnitude is corrupt: a recorded edge's are below ~1e4
(τ² p̈ of an edge up to a minute long); near a float's range they would overflow in a roll-out."""


def _check_graph(graph: SkillGraph, q: QTable, search: tuple[str, ...]) -> None:
    """Refuse a graph whose Q rows, directions or primitives cannot be the skill's own (InputError)."""
    if not graph.states:
        raise InputError("entry 'graph': no states (a skill knows at least its start)")
    for s, state in enumerate(graph.states):
        if q.n_actions(s) != len(state.actions):
            raise InputError(
                f"the Q table does not match the graph: state {s} has {len(state.actions)} actions, "
                f"its Q row {q.n_actions(s)} values"
            )
        values = q.row(s)
        if values and max(abs(v) for v in values) > MAX_Q:
            raise InputError(
                f"Q table: state {s}: a value of {max(values, key=abs):.3g}; expected within ±{MAX_Q:.0e}"
            )
        _check_pose(state.place, f"graph: state {s}")
        for a, action in enumerate(state.actions):
            where = f"graph: state {s} action {a}"
            if action.direction is not None and len(action.direction) != len(search):
                raise InputError(
                    f"{where}: direction {list(action.direction)} has {len(action.direction)} components; "
                    f"expected {len(search)}, one per searched DOF ({' '.join(search)})"
                )
            edge = action.edge
            if edge is None:
                continue
            if tuple(edge.search) != search:
                raise InputError(
                    f"{where}: edge explored in {' '.join(edge.search)}; expected {' '.join(search)}"
                )
            for name, dmp in (("dmp", edge.dmp), ("reverse_dmp", edge.reverse_dmp)):
                for end in ("start_position", "goal_position"):
                    _check_position(getattr(dmp, end), f"{where}: {name}.{end}")
                if float(np.max(np.abs(dmp.weights))) > MAX_FORCING_WEIGHT:
                    raise InputError(
                        f"{where}: {name}.weights reach {float(np.max(np.abs(dmp.weights))):.3g}; "
                        f"expected at most {MAX_FORCING_WEIGHT:.0e} (a corrupt primitive)"
                    )


def _check_pose(place: Any, where: str) -> None:
    if isinstance(place, Pose):
        _check_position(place.position, where)


def _check_position(position: Any, where: str) -> None:
    p = np.asarray(position, dtype=float)
    if not (np.all(np.abs(p) <= REACH) and float(np.linalg.norm(p)) <= REACH):  # abs first: no overflow
        values = [float(v) for v in p]
        raise InputError(
            f"{where} = {values} m: expected within {REACH} m of the fixed part (the arm's reach)"
        )


def _decoded(value: Any, name: str) -> Any:
    """``_decode_arrays(value)``, an :class:`InputError` naming the entry on a malformed array."""
    try:
        return _decode_arrays(value)
    except (TypeError, ValueError, KeyError) as exc:
        raise InputError(f"entry {name!r}: a malformed array ({exc})") from None


def _entry(body: Mapping[str, Any], name: str) -> Any:
    try:
        return body[name]
    except KeyError:
        raise InputError(f"missing entry {name!r}") from None


def _search(value: Any) -> tuple[str, ...]:
    axes = " ".join(SEARCH_AXES)
    if not isinstance(value, list) or not value:
        raise InputError(f"entry 'search' = {value!r}: expected a non-empty list among {axes}")
    for axis in value:
        if axis not in SEARCH_AXES:
            raise InputError(f"entry 'search': {axis!r} is not a DOF; expected among {axes}")
    if len(set(value)) != len(value):
        raise InputError(f"entry 'search' = {value!r}: a DOF is named twice")
    return tuple(value)


def _learning(value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise InputError(f"entry 'learning': expected a mapping, got {type(value).__name__}")
    from takeapart.config import MAX_SEED

    files = value.get("scene_files", {})

    def digest(d: object) -> bool:
        return isinstance(d, str) and len(d) == 64 and set(d) <= set("0123456789abcdef")

    if not (isinstance(files, Mapping) and all(digest(d) for d in files.values())):
        raise InputError(f"entry 'learning': scene_files = {files!r:.60}: expected SHA-256 digests by field")
    world = value.get("world", "sim")
    if not (isinstance(world, str) and world in ("sim", "pointmass")):  # not ``in`` on an array
        raise InputError(f"entry 'learning': world = {world!r}: expected 'sim' or 'pointmass'")
    for name in ("seed", "run_seed", "episodes"):
        if name not in value:
            continue
        n = value[name]
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_SEED:
            raise InputError(f"entry 'learning': {name} = {n!r:.40}: expected an integer from 0 to 2**64 - 1")
    for name in SAFETY_LIMITS:  # the task's, kept in the skill's ``learning`` entry
        if name not in value:
            continue
        problem = check_safety_limit(name, value[name])
        if problem is not None:
            raise InputError(f"entry 'learning': {problem}")
    return dict(value)


def _check_scene_file_names(scene: str, learning: Mapping[str, Any]) -> None:
    """``learning.scene_files`` names only file fields of the scene's parameters."""
    from takeapart.tasks import scene_params_class

    cls = scene_params_class(scene)
    fields = [f.name for f in dataclasses.fields(cls) if f.metadata.get("relative_path")]
    for name in learning.get("scene_files", {}):
        if name not in fields:
            raise InputError(
                f"entry 'learning': scene_files names {name!r}; expected file fields of the {scene} scene's "
                f"parameters ({', '.join(fields) or 'none'})"
            )


def _check_run(run: RunState, learning: Mapping[str, Any], n_states: int) -> None:
    """The run state against the rest of the skill: one roll-out per episode that ran, paths through
    states of the graph."""
    episodes = learning.get("episodes", len(run.roll_outs))
    if episodes != len(run.roll_outs):
        raise InputError(
            f"entry 'run': {len(run.roll_outs)} roll-outs, but entry 'learning' says episodes = {episodes}"
        )
    for i, st in enumerate(run.roll_outs):
        beyond = [s for s in st.path if s >= n_states]
        if beyond:
            raise InputError(
                f"entry 'run'.roll_outs[{i}].path: state {beyond[0]}, expected ids of the graph's {n_states}"
            )


def _ilc(value: Any) -> dict[str, Any] | None:
    if value is None:
        return None
    from takeapart.assembly.ilc import ForceILC

    data = _decoded(value, "ilc")
    try:
        ForceILC.from_dict(data)
    except InputError as exc:
        raise InputError(f"entry 'ilc': {exc}") from None
    return data


def _assembly_settings(body: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The entries ``assembly_config`` and ``ilc_config`` (absent before version 2: none), validated as
    a task file's ``[assembly]`` and ``[ilc]`` are; the keys given are kept."""
    from takeapart.assembly.executor import ExecutionConfig
    from takeapart.assembly.ilc import ILCConfig

    out: list[dict[str, Any]] = []
    for name, cls in (("assembly_config", ExecutionConfig), ("ilc_config", ILCConfig)):
        value = body.get(name, {})
        if not isinstance(value, Mapping):
            raise InputError(f"entry {name!r}: expected a mapping, got {type(value).__name__}")
        limits = sorted(set(SAFETY_LIMITS) & set(value)) if name == "assembly_config" else []
        if limits:
            raise InputError(
                f"entry {name!r}: {limits[0]} is not an assembly setting (the skill's safety "
                "limits are in 'learning')"
            )
        config = dataclass_from_mapping(cls, value, where=f"entry {name!r}:")
        out.append({key: getattr(config, key) for key in value})
    return out[0], out[1]


def _check_greedy_path(graph: DisassemblyGraph[Any, Any, Any], path: tuple[tuple[int, int], ...]) -> None:
    """A greedy path is a route of explored edges: from the start, each step leaving the state the one
    before arrived at, the last arriving at a target."""
    here = 0
    for i, (s, a) in enumerate(path):
        if not (0 <= s < len(graph) and 0 <= a < len(graph.states[s].actions)):
            raise InputError(f"greedy_path: ({s}, {a}) is not an action of the graph")
        if s != here:
            raise InputError(
                f"greedy_path: step {i} leaves state {s}, but the path is at state {here}; expected "
                "a route from the start"
            )
        action = graph.states[s].actions[a]
        if action.destination is None or action.edge is None:
            raise InputError(f"greedy_path: step {i} ({s}, {a}) is not an explored edge")
        here = action.destination
    if path and graph.states[here].kind is not StateKind.TARGET:
        raise InputError(
            f"greedy_path: ends in state {here}, a {graph.states[here].kind.value}; expected a target"
        )


def _greedy_path(value: Any) -> tuple[tuple[int, int], ...] | None:
    if value is None:
        return None

    def index(v: Any) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and v >= 0

    if not isinstance(value, list) or not all(
        isinstance(p, list) and len(p) == 2 and index(p[0]) and index(p[1]) for p in value
    ):
        raise InputError(
            "entry 'greedy_path': expected null or a list of [state, action] pairs of integers; "
            f"got {value!r}"
        )
    return tuple((int(s), int(a)) for s, a in value)


class _NonFinite(ValueError):
    """A number of a skill file that is NaN or infinite (the text of the number)."""


def _refuse_constant(name: str) -> float:
    """``json.loads``'s hook for ``NaN``, ``Infinity`` and ``-Infinity``, which no skill holds."""
    raise _NonFinite(name)


def _finite_float(text: str) -> float:
    """``json.loads``'s hook for numbers with a fraction or exponent: ``1e999`` would be inf."""
    value = float(text)
    if not math.isfinite(value):
        raise _NonFinite(text)
    return value


def _sized_int(text: str) -> int:
    """``json.loads``'s hook for integers: one with more digits than a float's range is refused (as
    not finite), so every number of a skill converts to a float."""
    if len(text.lstrip("-")) > 308:
        raise _NonFinite(f"{text[:12]}... ({len(text)} digits)")
    return int(text)


def _checksum(body: Mapping[str, Any]) -> str:
    canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def skill_path(path: str | Path) -> Path:
    """The skill file of ``path``: the file itself when it is one (whatever its name), ``path/skill.json``
    for a results folder (an existing folder, or a name without a suffix), else ``path``."""
    p = Path(path)
    if p.exists() and not p.is_dir():  # a file, or something that is not one (refused when read)
        return p
    return p / SKILL_FILE if p.is_dir() or not p.suffix else p


def skill_bytes(skill: Skill) -> bytes:
    """The content of ``skill``'s file (what :func:`save_skill` writes), for writing it beside other
    results with :func:`takeapart.io.write_files_atomic`."""
    body = skill.to_dict()
    document = {
        "format": FORMAT,
        "version": VERSION,
        "written_by": f"takeapart {__version__}",
        "sha256": _checksum(body),
        "skill": body,
    }
    return (json.dumps(document, indent=1, sort_keys=True, allow_nan=False) + "\n").encode("utf-8")


def save_skill(skill: Skill, path: str | Path) -> Path:
    """Write ``skill`` to ``path`` (a file, or a folder that gets ``skill.json``), atomically."""
    return write_bytes_atomic(skill_path(path), skill_bytes(skill))


def load_skill(path: str | Path) -> Skill:
    """Read a skill file (or a results folder holding ``skill.json``); refuse anything else clearly."""
    p = skill_path(path)
    if p.exists() and not p.is_file():
        raise SkillFileError(f"{p}: not a regular file; expected a skill file or the --out folder of 'learn'")
    if not p.is_file():
        given = Path(path)
        if not given.exists() and p != given:  # a name without a suffix, taken for a results folder
            raise SkillFileError(
                f"{given}: no such skill file or results folder (give a skill file or the --out folder "
                "of 'learn')"
            )
        raise SkillFileError(f"{p}: no such skill file (give a skill file or the --out folder of 'learn')")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise SkillFileError(
            f"{p}: cannot be read ({exc.strerror}); expected a readable skill file"
        ) from None
    try:
        document = json.loads(
            raw.decode("utf-8"),
            parse_constant=_refuse_constant,
            parse_float=_finite_float,
            parse_int=_sized_int,
        )
    except UnicodeDecodeError:
        raise SkillFileError(f"{p}: not a skill file (binary content)") from None
    except json.JSONDecodeError as exc:
        raise SkillFileError(f"{p}: not a skill file, or truncated: invalid JSON ({exc})") from None
    except _NonFinite as exc:
        raise SkillFileError(
            f"{p}: corrupt: the number {exc} is not finite or out of range; a skill holds finite numbers"
        ) from None
    except RecursionError:
        raise SkillFileError(f"{p}: not a skill file (nested too deeply)") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise SkillFileError(f"{p}: not a skill file (no 'format': {FORMAT!r} header)")
    version = document.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise SkillFileError(f"{p}: bad format version {version!r}; expected an integer ≥ 1")
    if version > VERSION:
        raise SkillFileError(
            f"{p}: written by a newer takeapart (skill format version {version}, this one reads up to "
            f"{VERSION}); upgrade takeapart"
        )
    body = document.get("skill")
    if not isinstance(body, dict):
        raise SkillFileError(f"{p}: no 'skill' content")
    if document.get("sha256") != _checksum(body):
        raise SkillFileError(f"{p}: corrupt: the content does not match its checksum")
    try:
        return Skill.from_dict(body)
    except InputError as exc:
        raise SkillFileError(f"{p}: {exc}") from None


def scene_params_problem(skill: Skill, source: str) -> str | None:
    """What is wrong with ``skill``'s scene parameters, as the assembly builds its scene from them (a
    layout file that is gone, a negative clearance), or None. Not a check of :func:`load_skill`: a
    skill whose layout file has moved can still be shown. A file the scene was built from whose content
    changed since (:func:`scene_files_problem`) is a problem too."""
    from takeapart.config import dataclass_from_table
    from takeapart.tasks import scene_params_class

    try:
        params = dataclass_from_table(
            scene_params_class(skill.scene), skill.scene_params, source=source, section="scene_params"
        )
    except InputError as exc:
        return str(exc)
    return scene_files_problem(skill, params, source)


def skill_overview(skill: Skill) -> dict[str, Any]:
    """What a skill holds, as plain data (``takeapart show``): its states with their places in the
    searched DOFs, their actions (direction, where they lead, Q, and the recorded edge's duration and
    peak wrench), the greedy disassembly, whether an ILC correction is stored, the assembly
    settings kept from the task file, and the run's roll-outs when it can be resumed.

    Places are in the object frame: positions in mm, rotations as the rotation vector's components in
    degrees (the bulb's assembled start is the origin, turned by 0°).
    """

    def place(pose: Pose) -> dict[str, float]:
        rotation = np.degrees(rotation_error(pose.quaternion, (1.0, 0.0, 0.0, 0.0)))
        out = {}
        for dof in skill.search:
            i = SEARCH_AXES.index(dof)  # x y z rx ry rz
            if i < 3:
                out[f"{dof}_mm"] = round(1e3 * pose.position[i], 2)
            else:
                out[f"{dof}_deg"] = round(float(rotation[i - 3]), 2)
        return out

    states = []
    for state in skill.graph.states:
        actions = []
        for a, action in enumerate(state.actions):
            edge = action.edge
            actions.append(
                {
                    "direction": None
                    if action.direction is None
                    else describe_direction(action.direction, skill.search),
                    "to": action.destination,
                    "q": round(skill.q.get(state.id, a), 4),
                    "explored": edge is not None,
                    "dropped": action.dropped,
                    "duration_s": None if edge is None else round(edge.duration, 3),
                    "peak_force_N": None if edge is None else round(edge.peak_force, 2),
                    "peak_torque_Nm": None if edge is None else round(edge.peak_torque, 3),
                }
            )
        states.append(
            {"id": state.id, "kind": state.kind.value, "place": place(state.place), "actions": actions}
        )
    path = [] if skill.greedy_path is None else [list(step) for step in skill.greedy_path]
    return {
        "task": skill.task,
        "scene": skill.scene,
        "search": list(skill.search),
        "learning": {k: skill.learning[k] for k in ("seed", "episodes", "run_seed") if k in skill.learning},
        "states": states,
        "greedy_path": path,
        "greedy_duration_s": round(sum(e.duration for e in skill.greedy_edges()), 3) if path else None,
        "ilc_cycles": None if skill.ilc is None else int(skill.ilc.get("cycles", 0)),
        "ilc": None if skill.ilc is None else _ilc_overview(skill.ilc),
        "assembly_config": dict(skill.assembly_config),
        "ilc_config": dict(skill.ilc_config),
        "run": None
        if skill.run is None
        else {
            "roll_outs": len(skill.run.roll_outs),
            "actions": [st.actions for st in skill.run.roll_outs],
            "sim_time_s": round(float(skill.run.explorer["sim_time"]), 3),
        },
    }


def _ilc_overview(stored: dict[str, Any]) -> dict[str, Any]:
    """A stored ILC correction in brief: its settings and the largest offsets it learned."""
    from takeapart.assembly.ilc import ForceILC

    ilc = ForceILC.from_dict(stored)
    position = max((float(np.linalg.norm(e.position, axis=1).max()) for e in ilc.edges), default=0.0)
    rotation = max((float(np.linalg.norm(e.rotation, axis=1).max()) for e in ilc.edges), default=0.0)
    return {
        "config": dataclasses.asdict(ilc.config),
        "largest_offset_mm": round(position * 1e3, 4),
        "largest_rotation_deg": round(math.degrees(rotation), 4),
    }


def skill_from_learner(
    task: Any,
    learner: Any,
    *,
    explorer: ExplorerConfig,
    extra: Mapping[str, Any] | None = None,
    scene_params: Any = None,
    run: RunState | None = None,
) -> Skill:
    """The skill a :class:`~takeapart.learning.hierarchical.HierarchicalLearner` over the compliant
    explorer has learned on ``task`` (a :class:`~takeapart.tasks.Task`); ``scene_params`` are the
    parameters of the scene the run really used (e.g. with the maze's drawn start cell), by default
    the task's; ``run`` the run's state, to resume it from the skill.

    A snapshot: the graph and Q table are copied, so a learner that learns on does not change the
    skill. The task's safety limits (``force_limit``, ``torque_limit``) go into its ``learning``
    entry, where assembly reads them; ``extra`` adds to that entry (what ran: world, seeds, episodes).

    Raises:
        InputError: the learner's lower level is not the compliant explorer (its places are not
            :class:`~takeapart.geometry.Pose`, or its edges not :class:`RecordedEdge`).
    """
    for state in learner.graph.states:
        other = next(
            (a.edge for a in state.actions if a.edge is not None and not isinstance(a.edge, RecordedEdge)),
            None,
        )
        if not isinstance(state.place, Pose) or other is not None:
            what = type(state.place if other is None else other).__name__
            raise InputError(
                f"skill_from_learner: state {state.id} holds a {what}; expected the compliant explorer's "
                "Pose places and RecordedEdge edges (a skill stores its primitives)"
            )
    path = learner.greedy_path()
    limits = {k: getattr(task.task, k) for k in SAFETY_LIMITS}
    files = scene_file_digests(task.scene if scene_params is None else scene_params)
    learning = {
        **dataclasses.asdict(task.learning),
        **dataclasses.asdict(task.run),
        **limits,
        **({"scene_files": files} if files else {}),
        **dict(extra or {}),
        # a run state holds the roll-outs that ran: the skill's episodes are those
        **({"episodes": len(run.roll_outs)} if run is not None else {}),
    }
    return Skill(
        task=task.name,
        scene=task.task.scene,
        scene_params=dataclasses.asdict(task.scene if scene_params is None else scene_params),
        search=tuple(task.task.search),
        explorer=explorer,
        graph=copy.deepcopy(learner.graph),
        q=copy.deepcopy(learner.q),
        greedy_path=None if path is None else tuple((int(s), int(a)) for s, a in path),
        learning=learning,
        assembly_config={k: v for k, v in task.assembly.items() if k not in SAFETY_LIMITS},
        ilc_config=dict(task.ilc),
        run=run,
    )
