"""The grid maze: layout validation, the corridor follower, the flat stepper, the maze generator."""

from __future__ import annotations

import itertools
import json
import os
from pathlib import Path

import numpy as np
import pytest

from takeapart.errors import InputError, LayoutError
from takeapart.learning.graph import DisassemblyGraph
from takeapart.learning.hierarchical import HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import Observation, StateKind, Transition
from takeapart.worlds.gridmaze import (
    EXIT_SIDES,
    GRID_CODEC,
    MAX_LAYOUT_BYTES,
    STEPS,
    Cell,
    CellStepper,
    Corridor,
    CorridorFollower,
    Layout,
    Step,
    generate_maze,
    load_layout,
    paper_layout,
    parse_layout,
)


def layouts() -> list[Layout]:
    rng = np.random.default_rng(11)
    return [
        paper_layout(),
        generate_maze(4, 5, rng, exit_side="east"),
        generate_maze(5, 4, rng, loops=4, exit_side="south"),
        generate_maze(3, 7, rng, loops=2, exit_side="west"),
    ]


def test_paper_layout_is_the_documented_tree() -> None:
    layout = paper_layout()
    assert layout.shape == (6, 9)
    assert len(layout.corridor_cells) == 32
    assert layout.exits == ((0, 8),)
    degrees = [len(d) for c, d in layout.open_directions.items() if c not in layout.exits]
    assert degrees.count(1) == 4  # dead ends
    assert sum(d >= 3 for d in degrees) == 3  # junctions
    links = sum(len(d) for d in layout.open_directions.values()) // 2
    assert links == len(layout.corridor_cells) - 1  # a tree


def test_load_layout_reads_files_and_the_paper(tmp_path: Path) -> None:
    path = tmp_path / "m.txt"
    path.write_text("#E#\n#S#\n", encoding="utf-8")
    layout = load_layout(path)
    assert layout.start == (1, 1)
    assert layout.exits == ((0, 1),)
    assert load_layout("paper").rows == paper_layout().rows
    assert parse_layout(paper_layout().text()).rows == paper_layout().rows


MALFORMED = [
    ("ragged", b"#E#\n#.#\n#.\n", 3, 3, "row of 2 characters; expected 3"),
    ("ragged long", b"#E#\n#..#\n", 2, 4, "row of 4 characters; expected 3"),
    ("unknown", b"#E#\n#x#\n", 2, 2, "unknown character 'x'"),
    ("tab", b"#E#\n#.\t\n", 2, 3, "unknown character '\\t'"),
    ("no exit", b"###\n#.#\n", 1, 1, "no exit 'E'"),
    ("exit inside", b"#####\n#.E.#\n#####\n", 2, 3, "exit 'E' inside the maze"),
    ("exit walled in", b"#E###\n###.#\n#...#\n", 1, 2, "exit 'E' unreachable"),
    ("S cut off", b"#E###\n#.#S#\n#####\n", 2, 4, "start 'S' cut off"),
    ("cell cut off", b"#E###\n#.#.#\n#####\n", 2, 4, "corridor cell cut off"),
    ("two S", b"#E#\n#S#\n#S#\n", 3, 2, "a second start 'S' (the first is at 2:2)"),
    ("empty", b"", 1, 1, "the layout is empty"),
    ("blank lines", b"\n\n", 1, 1, "the layout is empty"),
    ("empty row", b"#E#\n\n#.#\n", 2, 1, "row of 0 characters"),
    ("binary NUL", b"#E#\n#.\x00\n", 2, 3, "binary data"),
    ("binary bytes", b"#E#\n\xff\xfe..\n", 2, 1, "binary data"),
    ("binary after a BOM", b"\xef\xbb\xbf#E#\n#\xff#\n", 2, 2, "binary data"),
    ("NUL after a BOM and bad bytes", b"\xef\xbb\xbf#E#\n#\x00\xff\n", 2, 2, "binary data"),
    ("too wide", b"E" + b"." * 100_000 + b"\n", 1, 201, "a row of 100001 cells; expected at most 200 cells"),
    ("too tall", b"E.\n" + b"..\n" * 300, 201, 1, "301 rows; expected at most 200 rows"),
]


@pytest.mark.parametrize(
    ("content", "line", "col", "what"), [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED]
)
def test_malformed_layout_names_file_line_column(
    tmp_path: Path, content: bytes, line: int, col: int, what: str
) -> None:
    path = tmp_path / "bad.txt"
    path.write_bytes(content)
    with pytest.raises(LayoutError) as exc:
        load_layout(path)
    message = str(exc.value)
    assert message.startswith(f"{path}:{line}:{col}: ")
    assert what in message
    assert "expected" in message
    assert "\n" not in message


def test_missing_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        load_layout(tmp_path / "nope.txt")
    with pytest.raises(InputError, match="is a directory"):
        load_layout(tmp_path)


def test_a_pipe_a_device_or_a_huge_file_is_refused_without_reading_it(tmp_path: Path) -> None:
    """A named pipe would block the read for ever, /dev/zero fill the memory: neither is read."""
    fifo = tmp_path / "maze.txt"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"maze\.txt: not a regular file .*expected a maze layout file"):
        load_layout(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        load_layout("/dev/zero")
    big = tmp_path / "big.txt"
    big.write_bytes(b"#" * (MAX_LAYOUT_BYTES + 1))
    with pytest.raises(InputError, match=f"big.txt: {MAX_LAYOUT_BYTES + 1} bytes; expected a layout file"):
        load_layout(big)


def test_crlf_and_trailing_newlines_are_accepted() -> None:
    assert parse_layout(b"#E#\r\n#S#\r\n\r\n").rows == ("#E#", "#S#")
    assert parse_layout("#E#\n#S#\n".encode("utf-8-sig")).rows == ("#E#", "#S#")


def test_two_exits_are_allowed_and_the_nearest_counts() -> None:
    layout = parse_layout("E...E\n")
    assert layout.exits == ((0, 0), (0, 4))
    # each cell counts the exit nearer to it, the second one too
    assert [layout.exit_distance[(0, c)] for c in range(5)] == [0, 1, 2, 1, 0]


@pytest.mark.parametrize("layout", layouts(), ids=lambda lay: lay.name)
def test_follower_stops_exactly_at_key_cells_and_passes_bends(layout: Layout) -> None:
    for start in layout.start_cells:
        follower = CorridorFollower(layout, start)
        key_cells = [c for c in layout.start_cells if layout.is_key_cell(c, start)]
        for origin in key_cells:
            for step in layout.open_directions[origin]:
                follower.position = origin
                tr = follower.explore(origin, step)
                cells = tr.edge.cells if tr.edge is not None else ()
                assert cells[0] == origin
                assert cells[1] == (origin[0] + step[0], origin[1] + step[1])
                for a, b in itertools.pairwise(cells):
                    assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
                    assert layout.is_open(b)
                # Every cell passed is a bend or a straight: two open neighbours, not the start, no exit.
                assert all(not layout.is_key_cell(c, start) for c in cells[1:-1])
                assert layout.is_key_cell(cells[-1], start)
                assert tr.moves == len(cells) - 1
                end = cells[-1]
                expected = (
                    StateKind.TARGET
                    if end in layout.exits
                    else StateKind.START
                    if end == start
                    else StateKind.PENALTY
                    if len(layout.open_directions[end]) == 1
                    else StateKind.DECISION
                )
                assert tr.arrival.kind is expected
                assert follower.position == end


def test_follower_goes_round_bends_to_the_exit() -> None:
    layout = parse_layout("E..#\n##.#\n#S.#\n####\n")
    follower = CorridorFollower(layout, (2, 1))
    start = follower.reset()
    assert start.kind is StateKind.START
    assert start.directions == ((0, 1),)
    tr = follower.explore((2, 1), (0, 1))
    assert tr.edge is not None
    assert tr.edge.cells == ((2, 1), (2, 2), (1, 2), (0, 2), (0, 1), (0, 0))
    assert tr.arrival.kind is StateKind.TARGET


def test_follower_stops_at_a_junction_and_a_dead_end() -> None:
    layout = parse_layout("#E###\n#.#.#\nS....\n#####\n".replace("S....", "S...#"))
    follower = CorridorFollower(layout, (2, 0))
    tr = follower.explore((2, 0), (0, 1))
    assert tr.edge is not None
    assert tr.edge.end == (2, 1)
    assert tr.arrival.kind is StateKind.DECISION
    assert set(tr.arrival.directions) == {(-1, 0), (0, 1), (0, -1)}
    tr = follower.explore((2, 1), (0, 1))
    assert tr.edge is not None
    assert tr.edge.cells == ((2, 1), (2, 2), (2, 3), (1, 3))
    assert tr.arrival.kind is StateKind.PENALTY
    assert tr.arrival.directions == ()
    back = follower.back(tr.edge)
    assert back.arrival.place == (2, 1)
    assert follower.position == (2, 1)


def test_a_mid_corridor_start_splits_its_corridor_unless_told_otherwise() -> None:
    layout = parse_layout("E.....\n######\n")  # the exit at (0, 0), a dead end at (0, 5)
    stops = CorridorFollower(layout, (0, 3))
    stops.explore((0, 3), (0, 1))
    tr = stops.explore((0, 5), (0, -1))
    assert tr.edge is not None
    assert tr.edge.end == (0, 3)
    assert tr.arrival.kind is StateKind.START
    runs_on = CorridorFollower(layout, (0, 3), stop_at_start=False)
    runs_on.explore((0, 3), (0, 1))
    tr = runs_on.explore((0, 5), (0, -1))
    assert tr.edge is not None
    assert tr.edge.cells == ((0, 5), (0, 4), (0, 3), (0, 2), (0, 1), (0, 0))
    assert tr.arrival.kind is StateKind.TARGET


def test_lower_levels_refuse_impossible_requests() -> None:
    layout = paper_layout()
    follower = CorridorFollower(layout, (4, 0))
    follower.reset()
    with pytest.raises(InputError, match="a wall"):
        follower.explore((4, 0), (1, 0 + 1))
    with pytest.raises(InputError, match="the part is at"):
        follower.explore((0, 0), (0, 1))
    with pytest.raises(InputError, match="not a corridor cell"):
        CorridorFollower(layout, (1, 1))
    with pytest.raises(InputError, match="not a corridor cell"):
        CellStepper(layout, (0, 8))
    # (True, 0) == (1, 0) and (4.0, 0) == (4, 0) as dict keys: without the check they became places
    # that GRID_CODEC cannot read back; a list was a bare "unhashable type" TypeError.
    expected = r"^paper: start .*, expected a \(row, column\) pair of integers$"
    for bad in [(True, 0), (4.0, 0), (4,), "40", None]:
        with pytest.raises(InputError, match=expected):
            CorridorFollower(layout, bad)  # type: ignore[arg-type]
    for cell in ([4, 0], np.array([4, 0]), (np.int64(4), np.int32(0))):
        level = CellStepper(layout, cell)  # type: ignore[arg-type]
        assert level.start == (4, 0)
        assert all(type(v) is int for v in level.reset().place)


@pytest.mark.parametrize("layout", layouts(), ids=lambda lay: lay.name)
@pytest.mark.parametrize("seed", range(3))
def test_states_found_are_the_key_cells_visited(layout: Layout, seed: int) -> None:
    rng = np.random.default_rng(seed)
    start = layout.start_cells[int(rng.integers(len(layout.start_cells)))]
    for level, episodes, is_state in (
        (CorridorFollower(layout, start), 5, lambda c: layout.is_key_cell(c, start)),
        (CellStepper(layout, start), 2, lambda c: True),
    ):
        recorder = Recording(level)
        lrn = HierarchicalLearner(recorder, LearningConfig(), rng)
        lrn.learn(episodes)
        places = [s.place for s in lrn.graph.states]
        assert len(places) == len(set(places))  # a place is one state
        assert set(places) == {c for c in recorder.cells if is_state(c)}
        assert lrn.graph.states[0].place == start
        assert lrn.graph.states[0].kind is StateKind.START
        for state in lrn.graph.states[1:]:
            assert state.kind is level.observe(state.place).kind


class Recording:
    """A lower level that notes every cell the part passes through."""

    def __init__(self, inner: CorridorFollower | CellStepper) -> None:
        self.inner = inner
        self.cells: set[Cell] = set()

    def _note(self, tr: Transition[Cell, Step, Corridor]) -> Transition[Cell, Step, Corridor]:
        assert tr.edge is not None
        self.cells.update(tr.edge.cells)
        return tr

    def reset(self) -> Observation[Cell, Step]:
        obs = self.inner.reset()
        self.cells.add(obs.place)
        return obs

    def explore(self, place: Cell, direction: Step) -> Transition[Cell, Step, Corridor]:
        return self._note(self.inner.explore(place, direction))

    def execute(self, edge: Corridor) -> Transition[Cell, Step, Corridor]:
        return self._note(self.inner.execute(edge))

    def back(self, edge: Corridor) -> Transition[Cell, Step, Corridor]:
        return self._note(self.inner.back(edge))

    def same_place(self, a: Cell, b: Cell) -> bool:
        return a == b

    def same_direction(self, a: Step, b: Step) -> bool:
        return a == b


@pytest.mark.parametrize("side", EXIT_SIDES)
@pytest.mark.parametrize(("rows", "cols", "loops"), [(3, 4, 0), (5, 5, 0), (4, 6, 3)])
def test_generated_mazes_are_valid_with_the_asked_exit_and_loops(
    side: str, rows: int, cols: int, loops: int
) -> None:
    layout = generate_maze(
        rows, cols, np.random.default_rng(rows * cols + loops), loops=loops, exit_side=side
    )
    assert layout.shape == (2 * rows + 1, 2 * cols + 1)
    (exit_cell,) = layout.exits
    r, c = exit_cell
    assert {"north": r == 0, "south": r == 2 * rows, "west": c == 0, "east": c == 2 * cols}[side]
    n_cells = len(layout.corridor_cells)
    n_links = sum(len(d) for d in layout.open_directions.values()) // 2
    assert n_links - n_cells + 1 == loops  # independent cycles: 0 is a perfect maze (a tree)
    assert len(layout.exit_distance) == n_cells  # connected (parse_layout checked it too)


def test_generator_is_seeded_and_checks_its_arguments() -> None:
    a = generate_maze(4, 4, np.random.default_rng(1), loops=2)
    assert a.rows == generate_maze(4, 4, np.random.default_rng(1), loops=2).rows
    assert a.rows != generate_maze(4, 4, np.random.default_rng(2), loops=2).rows
    with pytest.raises(InputError, match="exit_side"):
        generate_maze(3, 3, np.random.default_rng(0), exit_side="up")
    with pytest.raises(InputError, match="loops"):
        generate_maze(2, 2, np.random.default_rng(0), loops=99)
    assert set(STEPS) == {(-1, 0), (1, 0), (0, -1), (0, 1)}


def test_grid_graph_round_trips_through_json_exactly() -> None:
    layout = paper_layout()
    lrn = HierarchicalLearner(CorridorFollower(layout, (4, 0)), LearningConfig(), np.random.default_rng(0))
    lrn.learn(5)
    data = json.loads(json.dumps(lrn.graph.to_dict(GRID_CODEC)))
    back = DisassemblyGraph.from_dict(data, GRID_CODEC)
    assert [(s.id, s.kind, s.place, s.actions) for s in back.states] == [
        (s.id, s.kind, s.place, s.actions) for s in lrn.graph.states
    ]
    data["states"][0]["place"] = [4, "0"]
    with pytest.raises(InputError, match="grid cell"):
        DisassemblyGraph.from_dict(data, GRID_CODEC)


@pytest.mark.parametrize("loops", [-1, 1.5, True])
def test_generate_maze_refuses_a_bad_loop_count(loops: object) -> None:
    with pytest.raises(InputError, match=r"generate_maze: loops=.*, expected an integer >= 0"):
        generate_maze(3, 3, np.random.default_rng(0), loops=loops)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("rooms", "match"),
    [
        ((2.5, 3), r"rooms_rows=2\.5, expected an integer >= 1"),
        ((3, True), r"rooms_cols=True, expected an integer >= 1"),
        (("3", 3), r"rooms_rows='3', expected an integer >= 1"),
        ((3, 100), r"rooms_cols=100, expected at most 99 \(a layout has at most 200 cells a side\)"),
    ],
)
def test_generate_maze_refuses_a_bad_room_count(rooms: tuple[object, object], match: str) -> None:
    with pytest.raises(InputError, match=rf"generate_maze: {match}"):
        generate_maze(*rooms, np.random.default_rng(0))  # type: ignore[arg-type]
    assert generate_maze(np.int64(2), 3, np.random.default_rng(0)).shape == (5, 7)  # type: ignore[arg-type]


def test_generate_maze_refuses_a_seed_for_its_generator() -> None:
    # generate_maze(3, 3, 0) was "AttributeError: 'int' object has no attribute 'integers'"
    with pytest.raises(InputError, match=r"^generate_maze: rng is a int; expected a numpy Generator"):
        generate_maze(3, 3, 0)  # type: ignore[arg-type]


def test_generate_maze_takes_a_numpy_loop_count_as_an_int() -> None:
    plain = generate_maze(3, 3, np.random.default_rng(0), loops=2)
    assert generate_maze(3, 3, np.random.default_rng(0), loops=np.int64(2)) == plain  # type: ignore[arg-type]
