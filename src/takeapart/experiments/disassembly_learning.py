"""Autonomous disassembly learning (paper Sec. V, Figs. 4 and 5): the compliant explorer under Algorithm 1.

One *run* is one robot learning one task from scratch: a :class:`~takeapart.control.explorer.
CompliantExplorer` on a robot in the task's scene (the simulated Panda, or the point-mass analogue for
quick checks), driven by the :class:`~takeapart.learning.hierarchical.HierarchicalLearner` for the
task's number of roll-outs. Runs are independent (their seeds are spawned from the experiment's seed)
and run in parallel, one process each (joblib). For the maze each run starts in a random corridor cell
(paper Sec. V: "we kinesthetically guided the robot to the arbitrary place within the corridors").

Per run: high-level actions per roll-out (Fig. 5 bottom), the states found by kind, whether the last
roll-out disassembled, the greedy path and the first roll-out after which it is a shortest path of the
discovered graph, the peak contact wrench, simulated and wall time, and the graph's states and edges
projected into the searched plane for the picture (Fig. 5 top, Fig. 4). The first run's skill is kept.
Everything returned is data; :mod:`takeapart.experiments.learning_plots` draws it.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from takeapart.control.edges import RecordedEdge
from takeapart.control.explorer import CompliantExplorer
from takeapart.control.robot import Robot
from takeapart.errors import InputError
from takeapart.geometry import Pose
from takeapart.learning.graph import DisassemblyGraph
from takeapart.learning.hierarchical import EpisodeStats, HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import StateKind
from takeapart.learning.sarsa import QTable
from takeapart.scenes import SceneKind, register_scene, scene_kind
from takeapart.skill import RunState, random_stream_data, restore_random_stream
from takeapart.tasks import SAFETY_LIMITS

__all__ = [
    "WORLDS",
    "LearningResults",
    "RunResult",
    "build_robot",
    "check_resumable",
    "greedy_length",
    "learn_run",
    "learn_task",
    "learner_from_run_state",
    "plane_coordinates",
    "run_state_of",
    "shortest_path_length",
    "summary_from_results",
]

WORLDS = ("sim", "pointmass")
"""Where a run acts: the simulated Panda (MuJoCo), or the point-mass analogue of the scene."""

Graph = DisassemblyGraph[Pose, tuple[float, ...], RecordedEdge]


@dataclass(frozen=True)
class RunResult:
    """What one learning run found and cost."""

    index: int
    seed: int
    start: tuple[float, ...]
    """Where the run started: the maze's start cell (row, col), or () for the bulb."""
    actions: tuple[int, ...]
    """High-level actions per roll-out (explore, execute or back), failures included."""
    reached: tuple[bool, ...]
    """Per roll-out, whether it reached the target."""
    state_kinds: dict[str, int]
    """Number of discovered states per kind."""
    greedy_path_length: int
    """Steps of the final greedy policy from the start to the target (through an exact tie, the
    longest way it may take; the skill executes the shortest: :func:`greedy_length`); -1 if it does
    not get there."""
    shortest_path_length: int
    """Steps of a shortest start-to-target path in the discovered graph; -1 if the target is unknown."""
    greedy_optimal_after: int
    """The first roll-out (1-based) after which the greedy path is a shortest path in the graph as
    finally discovered, -1 if never (issue 5's definition)."""
    peak_force: float
    peak_torque: float
    sim_time: float
    wall_time: float
    robot_resets: int
    """Calls of the robot's ``reset()``: one per roll-out, or with ``[explorer] retrace_to_start`` one,
    plus one for every return to the start that failed."""
    retraced_returns: int
    """Roll-outs begun by running the previous one's path back (``retrace_to_start``)."""
    statement: str
    """Why the run did not disassemble (empty when it did)."""
    states: tuple[tuple[int, str, tuple[float, float]], ...]
    """``(id, kind, plane coordinates)`` of every state (see :func:`plane_coordinates`)."""
    edges: tuple[tuple[int, int, NDArray[np.float64]], ...]
    """``(from, to, (n, 2) polyline in the plane)`` of every explored edge."""
    skill: Any = field(default=None, repr=False, compare=False)
    """The learned :class:`~takeapart.skill.Skill` (kept for the first run only)."""
    greedy_path_lengths: tuple[int, ...] = ()
    """Steps of the greedy path after each roll-out (-1: it did not reach the target)."""
    greedy_stable_after: int = -1
    """The first roll-out from which the greedy path is a shortest one and stays so to the last; -1 if
    the final greedy path is not (optimism, Q0 above the returns, can lose it while untried actions
    are tried: see docs/learning.md)."""
    film: bytes | None = field(default=None, repr=False, compare=False)
    """The run's roll-outs as an animated GIF, when asked for (:data:`FILM_FILE`)."""
    film_speeds: tuple[float, ...] = field(default=(), compare=False)
    """How many times faster than the robot each roll-out of :attr:`film` plays (a roll-out a chapter:
    a long exploring roll-out is filmed less often than the short learned ones after it)."""
    interrupted_during: int | None = None
    """The roll-out (1-based) that Ctrl-C stopped, when the run was given as it stood after the one
    before (``learn_run(keep_on_interrupt=True)``); None for a run that went its course."""

    @property
    def film_speed(self) -> float | None:
        """How many times faster than the robot :attr:`film` plays where it plays fastest (None: no film)."""
        return max(self.film_speeds) if self.film_speeds else None

    @property
    def success(self) -> bool:
        """Disassembled in the last roll-out."""
        return bool(self.reached and self.reached[-1])

    @property
    def n_states(self) -> int:
        return sum(self.state_kinds.values())


@dataclass(frozen=True)
class LearningResults:
    """All runs of one task."""

    task: str
    scene: str
    """Its name in the registry of scenes (:mod:`takeapart.scenes`)."""
    world: str
    episodes: int
    seed: int
    runs: tuple[RunResult, ...]
    free_space: Any = field(default=None, repr=False, compare=False)
    """The scene's free-space description of the first run (for the picture)."""
    resumed_after: int = 0
    """Roll-outs the run had made before this call, when it went on from a skill (``resume``)."""

    def actions(self) -> NDArray[np.float64]:
        """(runs, episodes) high-level actions per roll-out."""
        return np.array([r.actions for r in self.runs], dtype=np.float64)


def plane_coordinates(scene: str, pose: Pose, start: Pose) -> tuple[float, float]:
    """A pose in the picture's plane of the scene (:attr:`takeapart.scenes.SceneKind.plane`): the bulb
    in (rotation about z [deg], z [mm]) from the start (Fig. 5 top: the casing gap unrolled), the maze
    in (x, y) [mm] of the object frame (Fig. 4), whichever DOFs were searched."""
    return scene_kind(scene).plane.coordinates(pose, start)


def shortest_path_length(graph: Graph) -> int:
    """Edges on a shortest path from the start (state 0) to a target over the explored edges; -1 if
    no target is reachable."""
    if not graph.states:
        return -1
    dist = {0: 0}
    todo = deque([0])
    while todo:
        s = todo.popleft()
        if graph.states[s].kind is StateKind.TARGET:
            return dist[s]
        for a in graph.states[s].actions:
            d = a.destination
            if d is not None and not a.dropped and d not in dist:
                dist[d] = dist[s] + 1
                todo.append(d)
    return -1


def greedy_length(learner: HierarchicalLearner[Any, Any, Any]) -> int:
    """Steps of the learner's greedy policy to the target, the longest way its exact ties may take
    (:meth:`~takeapart.learning.hierarchical.HierarchicalLearner.greedy_routes`), so that it is a
    shortest path only if every way is; -1 when some way does not get there."""
    routes = learner.greedy_routes()
    return -1 if routes is None else max(len(r) for r in routes)


def _has_start_cell(params: Any) -> bool:
    """Whether a scene's parameters have the ``start_cell`` field a run's start is given in."""
    return "start_cell" in {f.name for f in dataclasses.fields(params)}


FILM_FILE = "rollouts.gif"
"""The learning film's file in a ``learn`` or ``demo`` output folder: run 0's roll-outs, animated."""


def film_entry(result: RunResult, file: str, **where: int) -> dict[str, Any]:
    """``summary.json``'s ``film``: its file, ``where`` (``run=0``), how many times faster than the
    robot it plays where it plays fastest (``speed``), and each roll-out's (``roll_out_speeds``)."""
    return {"file": file, **where, "speed": result.film_speed, "roll_out_speeds": list(result.film_speeds)}


def film_pace(speeds: Sequence[float], sign: str = "x") -> str:
    """How fast a learning film plays, in words: "20x", or "20x to 80x (roll-out by roll-out: 80x, …)"
    (``sign`` "×" for a page)."""
    if not speeds:
        return "an unknown pace"
    low, high = min(speeds), max(speeds)
    if low == high:
        return f"{high:g}{sign}"
    each = ", ".join(f"{v:g}{sign}" for v in speeds)
    return f"{low:g}{sign} to {high:g}{sign} (roll-out by roll-out: {each})"


def build_robot(task: Any, world: str, *, start_cell: tuple[int, int] | None, seed: int) -> tuple[Robot, Any]:
    """The robot of one run and the free-space description of its scene (for pictures).

    ``sim``: the MuJoCo Panda in the task's scene. ``pointmass``: the scene's analogue for a point mass
    (:mod:`takeapart.worlds.pointmass`), built from the same scene parameters where they apply.
    """
    kind = scene_kind(task.task.scene)
    scene_params = task.scene
    if start_cell is not None:
        if not _has_start_cell(scene_params):
            raise InputError(f"start_cell = {start_cell}: the scene {task.task.scene!r} has no start cells")
        scene_params = dataclasses.replace(scene_params, start_cell=start_cell)
    if world == "sim":
        from takeapart.worlds.sim.panda import PandaRobot

        scene = kind.resolve("build")(scene_params)
        return PandaRobot(scene, seed=seed), scene.free_space
    if world == "pointmass":
        from takeapart.worlds import pointmass as pm

        geometry = _point_mass_analogue(task.task.scene, kind)(scene_params)
        params = pm.PointMassParams(friction=min(float(getattr(scene_params, "friction", 0.2)), 0.5))
        return pm.PointMassRobot(geometry, params, seed=seed), geometry
    raise InputError(f"world {world!r}: expected one of {', '.join(WORLDS)}")


def _point_mass_analogue(name: str, kind: SceneKind) -> Callable[[Any], Any]:
    """The scene's ``pointmass(params)``; InputError naming the scene if it has none."""
    analogue = kind.resolve("pointmass")
    if analogue is None:
        raise InputError(
            f"scene {name!r} has no point-mass analogue (SceneKind.pointmass); expected a scene that "
            "has one, such as the bulb or the maze, or the world 'sim'"
        )
    return analogue


def build_explorer(task: Any, robot: Robot, rng: np.random.Generator) -> CompliantExplorer:
    """The compliant explorer of ``task`` (its searched DOFs, ``[explorer]``, safety limits) on ``robot``."""
    return CompliantExplorer(
        robot,
        task.task.search,
        task.explorer,
        rng,
        force_limit=task.task.force_limit,
        torque_limit=task.task.torque_limit,
    )


def _statement(task: Any, learner: HierarchicalLearner[Any, Any, Any], stats: Sequence[EpisodeStats]) -> str:
    if stats and stats[-1].reached_target:
        return ""
    search = " ".join(task.task.search)
    start = learner.graph.states[0] if learner.graph.states else None
    if start is not None and not start.actions:
        stopped, probes = getattr(learner.lower, "start_limit_stops", (0, 0))
        if stopped and stopped == probes:
            limits = f"{task.task.force_limit:g} N, {task.task.torque_limit:g} N·m"
            return (
                f"no admissible direction at the start in the searched DOFs ({search}): {stopped} of its "
                f"{probes} probes reached the safety limits ({limits}) and count as blocked; expected "
                "probes that stay below them ([task] force_limit, torque_limit; [explorer] probe_force, "
                "probe_torque and the stiffnesses)"
            )
        also = (
            f" ({stopped} of its {probes} probes reached the safety limits and count as blocked)"
            if stopped
            else ""
        )
        return (
            f"no admissible direction at the start in the searched DOFs ({search}): the part cannot "
            f"move there, so this search cannot take it apart{also}"
        )
    if learner.exhausted:
        return (
            f"the target (free motion in {search}) was not reached: every way found in the searched DOFs "
            "was explored, and each ends in a dead end or was dropped after failing"
        )
    if not any(s.kind is StateKind.TARGET for s in learner.graph.states):
        n = len(stats)
        return (
            f"the target (free motion in {search}) was not found in {n} roll-out{'s' if n != 1 else ''} "
            f"of at most {learner.config.max_actions} actions; some ways were not explored yet"
        )
    last = stats[-1]
    return f"the last roll-out did not reach the target ({last.actions} actions, {last.failures} failed)"


def optimal_roll_outs(greedy_lengths: Sequence[int], shortest: Sequence[int]) -> tuple[int, int]:
    """``(after, stable_after)`` (1-based roll-outs, -1 if none) from the greedy and the shortest path
    lengths after each roll-out: the first roll-out after which the greedy path is a shortest path of
    the graph as finally discovered (a later discovery of a shortcut counts), and the first from which
    it stays one to the last roll-out."""
    final = shortest[-1] if shortest else -1
    hits = [g != -1 and g == final and s == final for g, s in zip(greedy_lengths, shortest, strict=True)]
    after = hits.index(True) + 1 if any(hits) else -1
    stable = -1
    for i in range(len(hits) - 1, -1, -1):
        if not hits[i]:
            break
        stable = i + 1
    return after, stable


def run_state_of(
    learner: HierarchicalLearner[Any, Any, Any],
    explorer: CompliantExplorer,
    noise_rng: np.random.Generator | None,
    roll_outs: Sequence[EpisodeStats],
    greedy_lengths: Sequence[int],
    shortest: Sequence[int],
) -> RunState:
    """Where a run stands between two roll-outs (:class:`~takeapart.skill.RunState`): its roll-outs so
    far, the path lengths after each, the explorer's tallies and the three random streams (``noise_rng``:
    the robot's sensor noise, None for a robot that has none)."""
    return RunState(
        roll_outs=tuple(roll_outs),
        greedy_path_lengths=tuple(greedy_lengths),
        shortest_path_lengths=tuple(shortest),
        explorer=explorer.run_state(),
        random_streams={
            "learner": random_stream_data(learner.rng),
            "explorer": random_stream_data(explorer.rng),
            "robot": None if noise_rng is None else random_stream_data(noise_rng),
        },
    )


def learner_from_run_state(
    explorer: CompliantExplorer,
    config: LearningConfig,
    graph: Graph,
    q: QTable,
    state: RunState,
    *,
    noise_rng: np.random.Generator | None = None,
) -> HierarchicalLearner[Any, Any, Any]:
    """The learner of a run as it stood at the end of ``state``'s last roll-out, over ``graph`` and
    ``q`` (used as they are: pass copies to keep the originals), with the explorer's tallies and every
    random stream (the learner's, ``explorer.rng``, and ``noise_rng``, the robot's sensor noise, where
    it has one) set to ``state``'s: ``learn()`` on it goes on as the run would have. For a robot of
    one's own (``examples/your_own_robot.py``): a skill's :attr:`~takeapart.skill.Skill.run`, graph and
    Q table, and :func:`run_state_of` to make a new one."""
    learner: HierarchicalLearner[Any, Any, Any] = HierarchicalLearner(
        explorer, config, np.random.default_rng(), graph=graph, q=q
    )
    explorer.restore_run_state(state.explorer)
    if noise_rng is not None and state.random_streams["robot"] is None:
        raise InputError(
            "run state: no state of the robot's noise stream, though the robot has one (noise_rng); "
            "expected the run's own (resumed without it, the run would go on with other noise)"
        )
    for rng, name in ((learner.rng, "learner"), (explorer.rng, "explorer"), (noise_rng, "robot")):
        if rng is not None:
            restore_random_stream(rng, state.random_streams[name], f"run state: {name}")
    return learner


def learn_run(
    task: Any,
    *,
    index: int,
    episodes: int,
    seed: int,
    world: str = "sim",
    start_cell: tuple[int, int] | None = None,
    keep_skill: bool = False,
    on_episode: Callable[[int, EpisodeStats], None] | None = None,
    experiment_seed: int | None = None,
    scene_entry: SceneKind | None = None,
    film: bool = False,
    resume: Any = None,
    keep_on_interrupt: bool = False,
) -> RunResult:
    """One learning run of ``task`` (a :class:`~takeapart.tasks.Task`): Algorithm 1 for ``episodes``
    roll-outs on a fresh robot; the same seed gives the same run.

    ``resume``: a :class:`~takeapart.skill.Skill` with its run state (:attr:`~takeapart.skill.Skill.
    run`, checked by :func:`check_resumable`) to go on from: its graph, Q table, random streams and
    tallies, for ``episodes`` more roll-outs. The result is that of one run of all the roll-outs (the
    seed and start cell are the skill's; the wall time is this call's).

    ``keep_on_interrupt``: Ctrl-C (KeyboardInterrupt) during a roll-out gives the run as it stood
    after the roll-out before, the result (and skill) of a run of that many roll-outs, with
    :attr:`RunResult.interrupted_during`, instead of the exception (which stays when no roll-out had
    finished); without a film (it would show the roll-out that did not finish). A snapshot is kept
    after every roll-out for it.

    ``film``: also film the run's roll-outs, offscreen, into :attr:`RunResult.film` (the simulated
    Panda only; the pictures are taken between steps and change nothing of the run).

    ``scene_entry``: the task's scene as registered where the run was asked for, registered here too
    (a worker process knows only the bundled scenes and those of entry points, not one registered by
    :func:`~takeapart.scenes.register_scene` in the process that started it)."""
    if scene_entry is not None:
        register_scene(task.task.scene, scene_entry, replace=True)
    if resume is not None:
        check_resumable(task, resume, world, "the skill")
    wall0 = time.perf_counter()
    robot_seed, explorer_seed, learner_seed = (
        int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(3)
    )
    robot, _ = build_robot(task, world, start_cell=start_cell, seed=robot_seed)
    explorer = build_explorer(task, robot, np.random.default_rng(explorer_seed))
    noise = getattr(robot, "noise_rng", None)
    learner: HierarchicalLearner[Pose, tuple[float, ...], RecordedEdge]
    previous: tuple[EpisodeStats, ...] = ()
    greedy_lengths: list[int] = []
    shortest: list[int] = []

    def go_on_from(graph: Graph, q: QTable, state: RunState) -> HierarchicalLearner[Any, Any, Any]:
        return learner_from_run_state(explorer, task.learning, graph, q, state, noise_rng=noise)

    if resume is None:
        learner = HierarchicalLearner(explorer, task.learning, np.random.default_rng(learner_seed))
    else:
        learner = go_on_from(copy.deepcopy(resume.graph), copy.deepcopy(resume.q), resume.run)
        previous = resume.run.roll_outs
        greedy_lengths = list(resume.run.greedy_path_lengths)
        shortest = list(resume.run.shortest_path_lengths)
    total = len(previous) + episodes
    roll_out = [len(previous) + 1]  # the roll-out under way, for the film's captions
    camera = None
    if film:
        from takeapart.worlds.sim.render import LEARNING_FILM, FilmCamera

        def caption(clock: float) -> str:
            return f"roll-out {roll_out[0]}/{total}   {clock:6.1f} s"

        camera = FilmCamera(robot, LEARNING_FILM, caption)  # type: ignore[arg-type]  # checked there

    done: list[EpisodeStats] = list(previous)
    # (graph, Q, run state) at the end of the last finished roll-out, for an interrupted run
    last: list[tuple[Graph, QTable, RunState]] = []

    def after(i: int, st: EpisodeStats) -> None:
        greedy_lengths.append(greedy_length(learner))
        shortest.append(shortest_path_length(learner.graph))
        done.append(st)
        if keep_on_interrupt:  # one assignment: an interrupt finds the last snapshot whole
            state = run_state_of(learner, explorer, noise, done, greedy_lengths, shortest)
            last[:] = [(copy.deepcopy(learner.graph), copy.deepcopy(learner.q), state)]
        roll_out[0] = min(len(previous) + i + 2, total)
        if camera is not None and i < episodes - 1:
            camera.chapter()
        if on_episode is not None:
            on_episode(i, st)

    interrupted_during = None
    try:
        try:
            learner.learn(episodes, callback=after)
        except KeyboardInterrupt:
            if not keep_on_interrupt or not last:
                raise
            # the run as it stood after its last finished roll-out: the results of a shorter run
            interrupted_during = len(last[0][2].roll_outs) + 1
            graph, q, state = last[0]
            learner = go_on_from(graph, q, state)
            done[:] = state.roll_outs
            greedy_lengths[:] = state.greedy_path_lengths
            shortest[:] = state.shortest_path_lengths
            total = len(done)
        stats = tuple(done)
        # no film of an interrupted run: it would show the roll-out that did not finish
        film_gif: bytes | None = None
        film_speeds: tuple[float, ...] = ()
        if camera is not None and interrupted_during is None:
            film_gif, film_speeds = camera.gif()[0], camera.speeds
    finally:
        if camera is not None:
            camera.close()
    graph = learner.graph
    final_short = shortest_path_length(graph)
    optimal_after, stable_after = optimal_roll_outs(greedy_lengths, shortest)
    kinds = {k.value: sum(s.kind is k for s in graph.states) for k in StateKind}
    start_pose = graph.states[0].place if graph.states else Pose((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    scene = task.task.scene
    states = tuple(
        (s.id, s.kind.value, plane_coordinates(scene, s.place, start_pose))
        for s in graph.states
    )
    edges = []
    for s in graph.states:
        for a in s.actions:
            if a.edge is None or a.destination is None:
                continue
            dmp = a.edge.dmp
            roll = dmp.rollout(min(0.02, dmp.tau / 100))  # 20 ms a point; finer for a short edge (stable)
            pts = np.array(
                [
                    plane_coordinates(scene, Pose.of(p, q), start_pose)
                    for p, q in zip(roll.positions, roll.quaternions, strict=True)
                ]
            )
            edges.append((s.id, a.destination, pts))
    skill = None
    if keep_skill:
        from takeapart.skill import skill_from_learner

        extra = {
            "world": world,
            "run_seed": seed,  # and the episodes that ran, from the run state (skill_from_learner)
        }
        if experiment_seed is not None:
            extra["seed"] = experiment_seed
        params = task.scene
        if start_cell is not None:
            params = dataclasses.replace(params, start_cell=tuple(start_cell))
        run_state = run_state_of(learner, explorer, noise, stats, greedy_lengths, shortest)
        skill = skill_from_learner(
            task, learner, explorer=task.explorer, extra=extra, scene_params=params, run=run_state
        )
    return RunResult(
        index=index,
        seed=seed,
        start=() if start_cell is None else tuple(float(c) for c in start_cell),
        actions=tuple(st.actions for st in stats),
        reached=tuple(st.reached_target for st in stats),
        state_kinds=kinds,
        greedy_path_length=greedy_length(learner),
        shortest_path_length=final_short,
        greedy_optimal_after=optimal_after,
        greedy_path_lengths=tuple(greedy_lengths),
        greedy_stable_after=stable_after,
        peak_force=explorer.peak_force,
        peak_torque=explorer.peak_torque,
        sim_time=explorer.sim_time,
        wall_time=time.perf_counter() - wall0,
        robot_resets=explorer.resets,
        retraced_returns=explorer.retraced_returns,
        statement=_statement(task, learner, stats),
        states=states,
        edges=tuple(edges),
        skill=skill,
        film=film_gif,
        film_speeds=film_speeds,
        interrupted_during=interrupted_during,
    )


class _QueueReporter:
    """``on_episode`` for a worker process: puts ``(index, stats)`` on a managed queue (picklable)."""

    def __init__(self, queue: Any) -> None:
        self.queue = queue

    def __call__(self, index: int, stats: EpisodeStats) -> None:
        self.queue.put((index, stats))


@contextlib.contextmanager
def _episode_relay(
    on_episode: Callable[[int, EpisodeStats], None] | None,
) -> Iterator[_QueueReporter | None]:
    """A picklable ``on_episode`` for worker processes whose calls reach ``on_episode`` here, from a
    thread that drains their queue (None when there is nothing to relay to)."""
    if on_episode is None:
        yield None
        return
    import multiprocessing
    import threading

    with multiprocessing.Manager() as manager:
        queue = manager.Queue()

        def drain() -> None:
            while (item := queue.get()) is not None:
                on_episode(*item)

        thread = threading.Thread(target=drain, daemon=True)
        thread.start()
        try:
            yield _QueueReporter(queue)
        finally:
            queue.put(None)
            thread.join()


def check_resumable(task: Any, skill: Any, world: str, source: str) -> None:
    """Refuse (InputError, naming ``source``, the skill's file) to go on learning ``skill`` with
    ``task`` in ``world`` unless the run can go on as it began: the skill holds its run state, and the
    task gives the scene, search, explorer and learning settings it was learned with (a start cell the
    task leaves open is the skill's). The task's ``[assembly]`` and ``[ilc]`` may differ."""
    from takeapart.skill import plain_data as _plain
    from takeapart.skill import scene_file_digests

    if skill.run is None:
        raise InputError(
            f"{source}: the skill holds no run state to go on from (it was assembled, or written by a "
            "takeapart older than skill format 3); learn anew, or resume the skill 'takeapart learn' wrote"
        )
    learned_in = skill.learning.get("world", "sim")  # as load_skill reads a skill without one
    if learned_in != world:
        raise InputError(
            f"--world {world}: the skill was learned in world {learned_in!r}; expected --world {learned_in}"
        )
    differences = []
    if skill.scene != task.task.scene:
        differences.append(f"[task] scene = {task.task.scene!r}, the skill's {skill.scene!r}")
    if tuple(skill.search) != tuple(task.task.search):
        differences.append(f"[task] search = {list(task.task.search)}, the skill's {list(skill.search)}")
    for name in SAFETY_LIMITS:
        given, learned = getattr(task.task, name), skill.learning.get(name)
        if _plain(given) != _plain(learned):
            differences.append(f"[task] {name} = {given!r}, the skill's {learned!r}")
    if not differences:
        tables = (
            ("scene", dataclasses.asdict(task.scene), skill.scene_params),
            ("explorer", dataclasses.asdict(task.explorer), dataclasses.asdict(skill.explorer)),
            ("learning", dataclasses.asdict(task.learning), skill.learning),
        )
        # a file the scene was built from (a maze's layout) by its content, wherever it is now
        learned_files = skill.learning.get("scene_files", {})
        given_files = scene_file_digests(task.scene)
        for table, given_table, learned_table in tables:
            for name, given in given_table.items():
                learned = learned_table.get(name)
                if table == "scene" and name == "start_cell" and given is None:
                    continue  # the run's drawn start, kept in the skill
                if table == "scene" and name in learned_files:
                    if given_files.get(name) != learned_files[name]:
                        differences.append(
                            f"[scene] {name} = {given!r}: not the content the skill was learned on "
                            f"(from {learned!r})"
                        )
                    continue
                if _plain(given) != _plain(learned):
                    differences.append(f"[{table}] {name} = {given!r}, the skill's {learned!r}")
    if differences:
        more = f" (and {len(differences) - 1} more)" if len(differences) > 1 else ""
        raise InputError(
            f"{source}: learned with other settings than {task.source} gives: {differences[0]}{more}; "
            "expected the task the skill was learned on"
        )
    cell = skill.scene_params.get("start_cell")
    if _has_start_cell(task.scene) and task.scene.start_cell is None and cell is not None:
        try:  # the run goes on from the skill's start cell, in the task's scene (as build_robot builds it)
            dataclasses.replace(task.scene, start_cell=cell)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{source}: entry 'scene_params': {exc}") from None
    for name in ("run_seed", "seed"):
        value = skill.learning.get(name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InputError(f"{source}: entry 'learning': {name} = {value!r}, expected an integer >= 0")


def learn_task(
    task: Any,
    *,
    runs: int,
    episodes: int,
    seed: int,
    jobs: int = 1,
    world: str = "sim",
    progress: Callable[[RunResult], None] | None = None,
    on_episode: Callable[[int, EpisodeStats], None] | None = None,
    film: bool = False,
    resume: Any = None,
    resume_source: str = "the skill",
    keep_on_interrupt: bool = False,
) -> LearningResults:
    """``runs`` independent learning runs of ``task``, ``jobs`` processes at a time (joblib).

    ``film``: film run 0's roll-outs (:attr:`RunResult.film`; the simulated Panda only).

    ``resume``: a skill (from ``resume_source``) whose run goes on for ``episodes`` more roll-outs, as
    one run (``runs`` 1) of its own seed (``seed`` must be the skill's experiment seed) from its start
    cell; refused unless :func:`check_resumable`. The results are those of the whole run.

    ``keep_on_interrupt``: with one run (``runs`` 1, which goes in this process whatever ``jobs``),
    Ctrl-C gives the run as it stood after its last finished roll-out (:func:`learn_run`); otherwise,
    in a process pool, KeyboardInterrupt ends everything.

    ``progress`` is called with each finished run (in order); ``on_episode`` after each roll-out of any
    run (with ``jobs > 1`` from a thread of this process, as the workers report them, in no set order).
    """
    for name, value, low in (
        ("runs", runs, 1),
        ("episodes", episodes, 1),
        ("jobs", jobs, 1),
        ("seed", seed, 0),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InputError(f"{name} = {value!r}: expected an integer >= {low}")
    if world not in WORLDS:
        raise InputError(f"world {world!r}: expected one of {', '.join(WORLDS)}")
    if film and world != "sim":
        raise InputError(
            f"a film of {task.name!r} is made on the simulated Panda only (world 'sim'), not {world!r}"
        )
    keep_on_interrupt = keep_on_interrupt and runs == 1
    jobs = min(jobs, runs)  # a process per run at most: one run goes in this process, keeping its roll-outs
    if resume is not None:
        check_resumable(task, resume, world, resume_source)
        if runs != 1 or seed != resume.learning["seed"]:
            raise InputError(
                f"resuming {resume_source}: runs = {runs}, seed = {seed}; expected the one run of the skill, "
                f"runs = 1 and its seed, {resume.learning['seed']}"
            )
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(runs)]
    if resume is not None:
        seeds = [resume.learning["run_seed"]]
    starts: list[tuple[int, int] | None] = [None] * runs
    kind = scene_kind(task.task.scene)
    if world == "pointmass":  # refused here, not in each worker
        _point_mass_analogue(task.task.scene, kind)
    else:
        kind.resolve("build")
    start_cells = kind.resolve("start_cells")
    if start_cells is not None and not _has_start_cell(task.scene):
        raise InputError(
            f"scene {task.task.scene!r} draws its runs' start cells (SceneKind.start_cells), but its "
            f"parameters {type(task.scene).__name__} have no start_cell field; expected one"
        )
    if start_cells is not None and resume is not None:
        cell = resume.scene_params.get("start_cell")
        starts = [None if cell is None else (int(cell[0]), int(cell[1]))]
    elif start_cells is not None:
        # The task's start cell for every run, else a random one of the scene's per run (the maze: a
        # corridor cell; the layout's S is not used, as `takeapart maze`, whose --start defaults to
        # random). Every such run knows its cell.
        fixed = task.scene.start_cell
        if fixed is not None:
            starts = [tuple(fixed)] * runs
        else:
            cells = list(start_cells(task.scene))
            if not cells:
                raise InputError(f"scene {task.task.scene!r}: start_cells(params) gave no cell to start from")
            rng = np.random.default_rng(seed)
            starts = [cells[int(i)] for i in rng.integers(len(cells), size=runs)]
    calls = [
        dict(
            index=i,
            episodes=episodes,
            seed=seeds[i],
            world=world,
            start_cell=starts[i],
            keep_skill=i == 0,
            film=film and i == 0,
            experiment_seed=seed,
            scene_entry=kind,
            resume=resume,
        )
        for i in range(runs)
    ]
    results: list[RunResult] = []
    if jobs == 1:
        for kw in calls:
            r = learn_run(task, on_episode=on_episode, keep_on_interrupt=keep_on_interrupt, **kw)
            results.append(r)
            if progress is not None:
                progress(r)
    else:
        from joblib import Parallel, delayed

        with _episode_relay(on_episode) as relay:
            parallel = Parallel(n_jobs=jobs, return_as="generator")
            for r in parallel(delayed(learn_run)(task, on_episode=relay, **kw) for kw in calls):
                results.append(r)
                if progress is not None:
                    progress(r)
    _, free_space = build_robot(task, world, start_cell=starts[0], seed=0)
    before = 0 if resume is None else len(resume.run.roll_outs)
    ran = len(results[0].actions)  # episodes (and those before) unless Ctrl-C stopped the one run
    return LearningResults(task.name, task.task.scene, world, ran, seed, tuple(results), free_space, before)


def summary_from_results(results: LearningResults) -> dict[str, Any]:
    """The ``summary.json`` of ``takeapart learn`` (keys listed in issue 5)."""
    actions = results.actions()
    runs = results.runs
    return {
        "task": results.task,
        "world": results.world,
        "runs": len(runs),
        "episodes": results.episodes,
        "seed": results.seed,
        "actions_mean": [round(float(v), 6) for v in actions.mean(axis=0)],
        "actions_std": [round(float(v), 6) for v in actions.std(axis=0)],
        "actions": [list(r.actions) for r in runs],
        "states": [r.n_states for r in runs],
        "state_kinds": [r.state_kinds for r in runs],
        "success": [r.success for r in runs],
        "greedy_path_length": [r.greedy_path_length for r in runs],
        "shortest_path_length": [r.shortest_path_length for r in runs],
        "greedy_optimal_after": [r.greedy_optimal_after for r in runs],
        "greedy_path_lengths": [list(r.greedy_path_lengths) for r in runs],
        "greedy_stable_after": [r.greedy_stable_after for r in runs],
        "peak_force_N": [round(r.peak_force, 4) for r in runs],
        "peak_torque_Nm": [round(r.peak_torque, 5) for r in runs],
        "sim_time_s": [round(r.sim_time, 3) for r in runs],
        "wall_time_s": [round(r.wall_time, 3) for r in runs],
        "robot_resets": [r.robot_resets for r in runs],
        "retraced_returns": [r.retraced_returns for r in runs],
        "start": [list(r.start) for r in runs],
        "statements": [r.statement for r in runs],
        **({"film": film_entry(runs[0], FILM_FILE, run=0)} if runs[0].film else {}),
        **({"resumed_after": results.resumed_after} if results.resumed_after else {}),
        **(
            {"interrupted_during": runs[0].interrupted_during}
            if runs[0].interrupted_during is not None
            else {}
        ),
    }
