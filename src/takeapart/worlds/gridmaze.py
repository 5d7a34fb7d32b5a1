"""The grid maze of the paper's Fig. 3: layouts, and the two lower levels that move in them.

Layout format (method.md §7): one line per row; ``#`` wall, ``.`` corridor, ``E`` exit (on the border),
an optional ``S`` start; every row the same length. Outside the grid is wall. A layout may have several
exits (each is a target state; "optimal" is then a shortest path to the nearest one). Every corridor cell
must connect to an exit, because a random start may be drawn anywhere.

Two implementations of :class:`~takeapart.learning.protocol.LowerLevel` over a layout, so that the same
:class:`~takeapart.learning.hierarchical.HierarchicalLearner` runs both sides of Fig. 3 (Table I):

- :class:`CorridorFollower` (hierarchical RL): from a key state, follow the chosen direction through
  bends and straights to the next junction (≥ 3 open neighbours: decision), dead end (1: penalty) or
  exit (target). The start, wherever it is, is the start state with all its open directions, and the
  follower stops there too (a mid-corridor start splits its corridor in two edges), so that every edge
  joins two neighbouring key states and no edge passes through a state.
- :class:`CellStepper` (the flat SARSA baseline): every corridor cell is a key state, every action is a
  single step.

In both, a state is a place (a cell), so its action list is every open direction of the cell, the way
back included. The edge is a :class:`Corridor`, the cells passed.
"""

from __future__ import annotations

import os
import stat
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path

import numpy as np

from takeapart.errors import InputError, LayoutError
from takeapart.learning.graph import Codec
from takeapart.learning.protocol import Observation, StateKind, Transition

__all__ = [
    "DIRECTION_NAMES",
    "EXIT_SIDES",
    "GRID_CODEC",
    "STEPS",
    "Cell",
    "CellStepper",
    "Corridor",
    "CorridorFollower",
    "Layout",
    "Step",
    "generate_maze",
    "load_layout",
    "paper_layout",
    "parse_layout",
]

Cell = tuple[int, int]
"""A grid cell ``(row, col)``, row 0 at the top (the first line of the file)."""
Step = tuple[int, int]
"""A direction: one of :data:`STEPS`, a ``(drow, dcol)`` unit step."""

STEPS: tuple[Step, ...] = ((-1, 0), (0, 1), (1, 0), (0, -1))
"""North, east, south, west: the order in which a cell lists its open directions."""
DIRECTION_NAMES: dict[Step, str] = dict(zip(STEPS, ("north", "east", "south", "west"), strict=True))
EXIT_SIDES: tuple[str, ...] = ("north", "east", "south", "west")

WALL, CORRIDOR, EXIT, START = "#", ".", "E", "S"
MAX_SIDE = 200
"""Most rows, and most cells a row, of a layout (the paper's maze is 6 × 9; a 200 × 200 grid is
40 000 cells, far more than a tabular learner is meant for, and its pictures would be unreadable)."""

_CHARS = WALL + CORRIDOR + EXIT + START
_EXPECTED_CHARS = "'#' (wall), '.' (corridor), 'E' (exit) or 'S' (start)"
PAPER_LAYOUT = "paper-6x9.txt"


@dataclass(frozen=True)
class Corridor:
    """An edge of the grid: the cells passed from the origin key state to the end one, both included."""

    cells: tuple[Cell, ...]

    @property
    def origin(self) -> Cell:
        return self.cells[0]

    @property
    def end(self) -> Cell:
        return self.cells[-1]

    @property
    def moves(self) -> int:
        """Cell moves along the corridor."""
        return len(self.cells) - 1

    def reversed(self) -> Corridor:
        return Corridor(self.cells[::-1])


def _cell_from_data(data: object) -> Cell:
    if not (isinstance(data, list | tuple) and len(data) == 2 and all(type(v) is int for v in data)):
        raise InputError(f"grid cell: {data!r}, expected [row, column] integers")
    return (data[0], data[1])


def _corridor_from_data(data: object) -> Corridor:
    if not isinstance(data, list | tuple) or len(data) < 2:
        raise InputError(f"grid corridor: {data!r}, expected a list of at least two [row, column] cells")
    return Corridor(tuple(_cell_from_data(c) for c in data))


GRID_CODEC: Codec[Cell, Step, Corridor] = Codec(
    encode_place=list,
    decode_place=_cell_from_data,
    encode_direction=list,
    decode_direction=_cell_from_data,
    encode_edge=lambda edge: [list(c) for c in edge.cells],
    decode_edge=_corridor_from_data,
)
"""Plain data for a grid graph (:meth:`DisassemblyGraph.to_dict`): cells and steps as ``[row, col]``,
a corridor as its list of cells; decoding checks the shapes and restores tuples exactly."""


@dataclass(frozen=True)
class Layout:
    """A validated maze layout (build it with :func:`parse_layout`, :func:`load_layout` or
    :func:`generate_maze`)."""

    rows: tuple[str, ...]
    """The lines of the layout, one string of ``#.ES`` per row."""
    name: str = "<layout>"
    """Where the layout came from (a path, ``paper``, or a generator's description), for messages."""

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.rows), len(self.rows[0])

    def is_open(self, cell: Cell) -> bool:
        """Whether ``cell`` is inside the grid and not a wall."""
        r, c = cell
        return 0 <= r < len(self.rows) and 0 <= c < len(self.rows[0]) and self.rows[r][c] != WALL

    @cached_property
    def corridor_cells(self) -> tuple[Cell, ...]:
        """Every open cell (exits and start included), row by row."""
        return tuple((r, c) for r, row in enumerate(self.rows) for c, ch in enumerate(row) if ch != WALL)

    @cached_property
    def exits(self) -> tuple[Cell, ...]:
        return tuple(cell for cell in self.corridor_cells if self.rows[cell[0]][cell[1]] == EXIT)

    @cached_property
    def start(self) -> Cell | None:
        """The ``S`` cell, if the layout has one."""
        return next((cell for cell in self.corridor_cells if self.rows[cell[0]][cell[1]] == START), None)

    @cached_property
    def start_cells(self) -> tuple[Cell, ...]:
        """Cells a random start is drawn from: every corridor cell but the exits."""
        exits = set(self.exits)
        return tuple(cell for cell in self.corridor_cells if cell not in exits)

    @cached_property
    def open_directions(self) -> dict[Cell, tuple[Step, ...]]:
        """For every corridor cell, its open neighbour directions in :data:`STEPS` order."""
        return {
            (r, c): tuple((dr, dc) for dr, dc in STEPS if self.is_open((r + dr, c + dc)))
            for r, c in self.corridor_cells
        }

    @cached_property
    def exit_distance(self) -> dict[Cell, int]:
        """Shortest number of cell moves from every corridor cell to the nearest exit (BFS)."""
        return _bfs(self.exits, self.open_directions)

    def is_key_cell(self, cell: Cell, start: Cell) -> bool:
        """Whether a corridor follower started at ``start`` would make ``cell`` a key state: the start,
        an exit, a dead end or a junction (every cell with other than two open neighbours)."""
        return cell == start or cell in self.exits or len(self.open_directions[cell]) != 2

    def text(self) -> str:
        """The layout in its file format."""
        return "\n".join(self.rows) + "\n"


def _bfs(sources: Iterable[Cell], neighbours: dict[Cell, tuple[Step, ...]]) -> dict[Cell, int]:
    dist = dict.fromkeys(sources, 0)
    queue = deque(dist)
    while queue:
        r, c = queue.popleft()
        for dr, dc in neighbours[(r, c)]:
            nxt = (r + dr, c + dc)
            if nxt not in dist:
                dist[nxt] = dist[(r, c)] + 1
                queue.append(nxt)
    return dist


# -- reading and checking layouts ------------------------------------------------------------------------


def _position(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of ``text``."""
    line = text.count("\n", 0, index) + 1
    return line, index - (text.rfind("\n", 0, index) + 1) + 1


def parse_layout(data: str | bytes, name: str = "<layout>") -> Layout:
    """Read and validate a layout (method.md §7); every problem raises :class:`LayoutError` as
    ``name:line:col: what was wrong; expected what``."""

    def fail(line: int, col: int, what: str, expected: str) -> LayoutError:
        return LayoutError(f"{name}:{line}:{col}: {what}; expected {expected}")

    if isinstance(data, bytes):
        nul = data.find(b"\x00")
        try:
            text = data.decode("utf-8-sig")  # tolerate the byte-order mark some editors write
        except UnicodeDecodeError as exc:
            # exc.start counts in the bytes after a byte-order mark, ``nul`` in ``data``
            bad = exc.start + len(data) - len(exc.object)
            bad = bad if nul < 0 else min(nul, bad)
            prefix = data[:bad].decode("utf-8-sig")  # valid: nothing before ``bad`` failed to decode
            line, col = _position(prefix, len(prefix))
            raise fail(
                line, col, "binary data, not a text file", "a text layout of " + _EXPECTED_CHARS
            ) from None
        if nul >= 0:
            line, col = _position(text, text.index("\x00"))
            raise fail(line, col, "binary data (a NUL byte), not a text file", "a text layout")
    else:
        text = data
    lines = [ln.removesuffix("\r") for ln in text.split("\n")]
    while lines and lines[-1] == "":
        lines.pop()
    if not lines:
        raise fail(1, 1, "the layout is empty", "one line per row of " + _EXPECTED_CHARS)

    width = len(lines[0])
    if width > MAX_SIDE:
        raise fail(1, MAX_SIDE + 1, f"a row of {width} cells", f"at most {MAX_SIDE} cells a row")
    if len(lines) > MAX_SIDE:
        raise fail(MAX_SIDE + 1, 1, f"{len(lines)} rows", f"at most {MAX_SIDE} rows")
    starts: list[Cell] = []
    for r, row_text in enumerate(lines):
        for c, ch in enumerate(row_text):
            if ch not in _CHARS:
                raise fail(r + 1, c + 1, f"unknown character {ch!r}", _EXPECTED_CHARS)
            if ch == START:
                if starts:
                    first = starts[0]
                    raise fail(
                        r + 1,
                        c + 1,
                        f"a second start 'S' (the first is at {first[0] + 1}:{first[1] + 1})",
                        "at most one 'S'",
                    )
                starts.append((r, c))
        if len(row_text) != width:
            raise fail(
                r + 1,
                min(len(row_text), width) + 1,
                f"row of {len(row_text)} characters",
                f"{width} like line 1 (every row the same length)",
            )
        if width == 0:
            raise fail(r + 1, 1, "empty row", "rows of " + _EXPECTED_CHARS)

    layout = Layout(rows=tuple(lines), name=name)
    rows, cols = layout.shape
    if not layout.exits:
        raise fail(1, 1, "no exit 'E' in the layout", "an 'E' on the border")
    for r, c in layout.exits:
        if 0 < r < rows - 1 and 0 < c < cols - 1:
            raise fail(
                r + 1,
                c + 1,
                "exit 'E' inside the maze",
                "every exit on the border (first or last row or column)",
            )
    for r, c in layout.exits:
        if not any(d for d in layout.open_directions[(r, c)] if (r + d[0], c + d[1]) not in layout.exits):
            raise fail(r + 1, c + 1, "exit 'E' unreachable (walled in)", "a corridor cell next to every exit")
    dist = layout.exit_distance
    if layout.start is not None and layout.start not in dist:
        r, c = layout.start
        raise fail(r + 1, c + 1, "start 'S' cut off from every exit", "a corridor from 'S' to an 'E'")
    for r, c in layout.corridor_cells:
        if (r, c) not in dist:
            raise fail(
                r + 1,
                c + 1,
                "corridor cell cut off from every exit",
                "every corridor cell connected to an 'E' (a random start may be drawn anywhere)",
            )
    return layout


MAX_LAYOUT_BYTES = 1_000_000
"""Largest layout file read (a 200 × 200 grid, the largest accepted, is 40 kB)."""


def load_layout(source: str | os.PathLike[str]) -> Layout:
    """Load a layout file, or ``"paper"``: the reconstruction of the paper's 6×9 maze shipped with the
    package (method.md §6)."""
    if str(source) == "paper":
        return paper_layout()
    path = Path(source)
    try:
        info = path.stat()
        if stat.S_ISREG(info.st_mode) and info.st_size > MAX_LAYOUT_BYTES:
            raise InputError(
                f"{path}: {info.st_size} bytes; expected a layout file of at most {MAX_LAYOUT_BYTES} bytes"
            )
        if not stat.S_ISREG(info.st_mode) and not stat.S_ISDIR(info.st_mode):
            raise InputError(f"{path}: not a regular file (a device or pipe); expected a maze layout file")
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file; expected a maze layout file or 'paper'") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory; expected a maze layout file or 'paper'") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror}); expected a readable layout file") from None
    return parse_layout(data, str(path))


def paper_layout() -> Layout:
    """The package's reconstruction of the 6×9 maze of the paper's Fig. 3 (a tree: 3 junctions, 4 dead
    ends, one exit)."""
    data = resources.files("takeapart").joinpath("data", "mazes", PAPER_LAYOUT).read_bytes()
    return parse_layout(data, "paper")


def generate_maze(
    rooms_rows: int,
    rooms_cols: int,
    rng: np.random.Generator,
    *,
    loops: int = 0,
    exit_side: str = "north",
) -> Layout:
    """A random maze of ``rooms_rows × rooms_cols`` rooms, as a ``(2 rooms_rows + 1) × (2 rooms_cols + 1)``
    layout: a perfect maze (a spanning tree, by randomised depth-first search) with ``loops`` extra
    walls knocked out (each closes a cycle) and one exit on ``exit_side`` (north, east, south or west).
    """
    for name, rooms in (("rooms_rows", rooms_rows), ("rooms_cols", rooms_cols)):
        if isinstance(rooms, bool | np.bool_) or not isinstance(rooms, int | np.integer):
            raise InputError(f"generate_maze: {name}={rooms!r}, expected an integer >= 1")
        if 2 * rooms + 1 > MAX_SIDE:
            raise InputError(
                f"generate_maze: {name}={rooms}, expected at most {(MAX_SIDE - 1) // 2} "
                f"(a layout has at most {MAX_SIDE} cells a side)"
            )
    rooms_rows, rooms_cols = int(rooms_rows), int(rooms_cols)
    if rooms_rows < 1 or rooms_cols < 1 or rooms_rows * rooms_cols < 2:
        raise InputError(f"generate_maze: {rooms_rows}×{rooms_cols} rooms, expected at least 2 rooms")
    if exit_side not in EXIT_SIDES:
        raise InputError(f"generate_maze: exit_side {exit_side!r}, expected one of {', '.join(EXIT_SIDES)}")
    if isinstance(loops, bool | np.bool_) or not isinstance(loops, int | np.integer) or loops < 0:
        raise InputError(f"generate_maze: loops={loops!r}, expected an integer >= 0")
    if not all(callable(getattr(rng, m, None)) for m in ("integers", "choice")):
        raise InputError(
            f"generate_maze: rng is a {type(rng).__name__}; expected a numpy Generator "
            "(np.random.default_rng(seed))"
        )
    grid = np.full((2 * rooms_rows + 1, 2 * rooms_cols + 1), WALL)
    grid[1::2, 1::2] = CORRIDOR
    seen = np.zeros((rooms_rows, rooms_cols), dtype=bool)
    stack = [(int(rng.integers(rooms_rows)), int(rng.integers(rooms_cols)))]
    seen[stack[0]] = True
    while stack:
        r, c = stack[-1]
        fresh = [
            (dr, dc)
            for dr, dc in STEPS
            if 0 <= r + dr < rooms_rows and 0 <= c + dc < rooms_cols and not seen[r + dr, c + dc]
        ]
        if not fresh:
            stack.pop()
            continue
        dr, dc = fresh[int(rng.integers(len(fresh)))]
        grid[2 * r + 1 + dr, 2 * c + 1 + dc] = CORRIDOR
        seen[r + dr, c + dc] = True
        stack.append((r + dr, c + dc))
    # Interior walls between two rooms: odd row and even column, or even row and odd column.
    walls = [
        (r, c)
        for r in range(1, grid.shape[0] - 1)
        for c in range(1, grid.shape[1] - 1)
        if grid[r, c] == WALL and (r % 2) != (c % 2)
    ]
    if loops > len(walls):
        raise InputError(f"generate_maze: loops={loops}, expected at most {len(walls)} for this size")
    for i in rng.choice(len(walls), size=loops, replace=False):
        grid[walls[int(i)]] = CORRIDOR
    side = EXIT_SIDES.index(exit_side)
    if side in (0, 2):  # north, south: a border cell above or below a room column
        col = 2 * int(rng.integers(rooms_cols)) + 1
        grid[0 if side == 0 else -1, col] = EXIT
    else:
        row = 2 * int(rng.integers(rooms_rows)) + 1
        grid[row, -1 if side == 1 else 0] = EXIT
    name = f"generated {rooms_rows}x{rooms_cols} rooms, {loops} loops, exit {exit_side}"
    return parse_layout("\n".join("".join(row) for row in grid), name)


# -- the lower levels ------------------------------------------------------------------------------------


class _GridLevel:
    """What both grid lower levels share: the part's cell, observations, replay and reversal."""

    def __init__(self, layout: Layout, start: Cell) -> None:
        pair = tuple(start) if isinstance(start, list | tuple | np.ndarray) else ()
        if len(pair) != 2 or not all(
            isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_) for v in pair
        ):
            raise InputError(f"{layout.name}: start {start!r}, expected a (row, column) pair of integers")
        start = (int(pair[0]), int(pair[1]))  # a list from a file, numpy integers: the place is a tuple
        if start not in layout.open_directions or start in layout.exits:
            raise InputError(f"{layout.name}: start {start} is not a corridor cell (nor may it be an exit)")
        self.layout = layout
        self.start = start
        self.position = start
        self._exits = frozenset(layout.exits)
        self._routes: dict[tuple[Cell, Step], Corridor] = {}
        # A grid is deterministic, and every value here is frozen: build each observation and each
        # transition once (the flat baseline makes hundreds of thousands of one-cell moves).
        self._observations = {cell: self._classify(cell) for cell in layout.corridor_cells}
        self._transitions: dict[Corridor, Transition[Cell, Step, Corridor]] = {}

    def observe(self, cell: Cell) -> Observation[Cell, Step]:
        """What the lower level reports at ``cell`` (a key state)."""
        return self._observations[cell]

    def _classify(self, cell: Cell) -> Observation[Cell, Step]:
        if cell in self._exits:
            return Observation(cell, StateKind.TARGET, ())
        directions = self.layout.open_directions[cell]
        if cell == self.start:
            return Observation(cell, StateKind.START, directions)
        if len(directions) == 1:
            return Observation(cell, StateKind.PENALTY, ())
        return Observation(cell, StateKind.DECISION, directions)

    def reset(self) -> Observation[Cell, Step]:
        self.position = self.start
        return self.observe(self.start)

    def explore(self, place: Cell, direction: Step) -> Transition[Cell, Step, Corridor]:
        if place != self.position:
            raise InputError(f"explore from {place}, but the part is at {self.position}")
        if direction not in self.layout.open_directions[place]:
            raise InputError(f"explore {direction} from {place}: a wall, expected an open direction")
        key = (place, direction)
        edge = self._routes.get(key)
        if edge is None:
            edge = self._routes[key] = self._route(place, direction)
        return self._move(edge)

    def execute(self, edge: Corridor) -> Transition[Cell, Step, Corridor]:
        if edge.origin != self.position:
            raise InputError(f"execute an edge from {edge.origin}, but the part is at {self.position}")
        return self._move(edge)

    def back(self, edge: Corridor) -> Transition[Cell, Step, Corridor]:
        if edge.end != self.position:
            raise InputError(f"back along an edge ending at {edge.end}, but the part is at {self.position}")
        return self._move(edge.reversed())

    def same_place(self, a: Cell, b: Cell) -> bool:
        return a == b

    def same_direction(self, a: Step, b: Step) -> bool:
        return a == b

    def _move(self, edge: Corridor) -> Transition[Cell, Step, Corridor]:
        self.position = edge.end
        tr = self._transitions.get(edge)
        if tr is None:
            tr = Transition(ok=True, arrival=self._observations[edge.end], edge=edge, moves=edge.moves)
            self._transitions[edge] = tr
        return tr

    def _route(self, cell: Cell, direction: Step) -> Corridor:
        raise NotImplementedError


class CorridorFollower(_GridLevel):
    """The hierarchical lower level: follow a corridor through bends to the next key cell (method.md §7).

    Key cells are junctions (≥ 3 open neighbours), dead ends (1), exits, and the start cell; with
    ``stop_at_start=False`` an edge runs on through the start (only a reset puts the part there), which
    is what a lower level that cannot tell its start from the corridor around it would do.
    """

    def __init__(self, layout: Layout, start: Cell, *, stop_at_start: bool = True) -> None:
        self._stops_at_start = stop_at_start
        super().__init__(layout, start)

    def _route(self, cell: Cell, direction: Step) -> Corridor:
        cells = [cell]
        step = direction
        # A validated layout has no junction-free ring, so the walk ends; the bound is a second guard.
        for _ in range(len(self.layout.corridor_cells) + 1):
            here = (cells[-1][0] + step[0], cells[-1][1] + step[1])
            cells.append(here)
            ways = self.layout.open_directions[here]
            if here in self._exits or (here == self.start and self._stops_at_start) or len(ways) != 2:
                return Corridor(tuple(cells))
            # A bend or a straight: go on by the way that is not back.
            step = ways[0] if ways[0] != (-step[0], -step[1]) else ways[1]
        raise LayoutError(f"{self.layout.name}: a corridor from {cell} never reaches a key cell")


class CellStepper(_GridLevel):
    """The flat baseline's lower level: every corridor cell is a key state, every action one step."""

    def _route(self, cell: Cell, direction: Step) -> Corridor:
        return Corridor((cell, (cell[0] + direction[0], cell[1] + direction[1])))
