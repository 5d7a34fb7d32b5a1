"""The disassembly graph: states in discovery order, action lists, matching by tolerance, plain data."""

from __future__ import annotations

import copy
from typing import Any

import pytest

from takeapart.errors import InputError
from takeapart.learning.graph import Codec, DisassemblyGraph
from takeapart.learning.protocol import StateKind


def near(a: float, b: float) -> bool:
    return abs(a - b) < 0.5


def test_states_are_numbered_in_discovery_order_with_their_actions() -> None:
    g: DisassemblyGraph[float, str, str] = DisassemblyGraph()
    assert g.add_state(StateKind.START, 0.0, ["a", "b"]) == 0
    assert g.add_state(StateKind.PENALTY, 3.0, ["ignored"]) == 1
    assert g.add_state(StateKind.TARGET, 9.0, ["ignored"]) == 2
    assert [a.direction for a in g.states[0].actions] == ["a", "b"]
    assert not any(a.explored for a in g.states[0].actions)
    (back,) = g.states[1].actions  # a penalty's only action is "back"
    assert back.is_back
    assert back.explored
    assert g.states[2].actions == []


def test_find_matches_within_tolerance_first_state_wins() -> None:
    g: DisassemblyGraph[float, str, str] = DisassemblyGraph()
    g.add_state(StateKind.START, 0.0, [])
    g.add_state(StateKind.DECISION, 1.0, [])
    assert g.find(0.3, near) == 0
    assert g.find(0.6, near) == 1
    assert g.find(5.0, near) is None


def test_merge_adds_only_unknown_directions() -> None:
    g: DisassemblyGraph[float, float, str] = DisassemblyGraph()
    g.add_state(StateKind.DECISION, 0.0, [0.0, 10.0])
    assert g.merge_directions(0, [0.2, 10.1, 20.0], near) == 1
    assert [a.direction for a in g.states[0].actions] == [0.0, 10.0, 20.0]
    g.add_state(StateKind.PENALTY, 1.0, [])
    assert g.merge_directions(1, [5.0], near) == 0


def test_plain_data_round_trip_through_a_codec() -> None:
    g: DisassemblyGraph[tuple[int, int], tuple[int, int], tuple[tuple[int, int], ...]] = DisassemblyGraph()
    g.add_state(StateKind.START, (0, 0), [(0, 1)])
    g.add_state(StateKind.TARGET, (0, 2), [])
    act = g.states[0].actions[0]
    act.edge, act.destination, act.failures = ((0, 0), (0, 1), (0, 2)), 1, 1
    codec = Codec(
        encode_place=list,
        decode_place=tuple,
        encode_direction=list,
        decode_direction=tuple,
        encode_edge=lambda e: [list(c) for c in e],
        decode_edge=lambda e: tuple(tuple(c) for c in e),
    )
    data = g.to_dict(codec)
    back = DisassemblyGraph.from_dict(data, codec)
    assert back.to_dict(codec) == data
    assert back.states[0].place == (0, 0)
    assert back.states[0].actions[0] == act


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ([], "expected a mapping"),
        ({"states": [{"id": 1, "kind": "start", "place": 0, "actions": []}]}, r"states\[0\]"),
        ({"states": [{"id": 0, "kind": "bend", "place": 0, "actions": []}]}, r"kind: 'bend'"),
        (
            {"states": [{"id": 0, "kind": "start", "place": 0, "actions": [{"destination": 4}]}]},
            r"destination: 4, expected a state id in \[0, 1\)",  # not "destination without edge"
        ),
        ({"states": [{"id": 0, "kind": "start", "place": 0, "actions": [{"failures": -1}]}]}, "failures"),
    ],
)
def test_from_dict_names_the_bad_entry(data: object, match: str) -> None:
    with pytest.raises(InputError, match=match):
        DisassemblyGraph.from_dict(data)


def valid_graph_data() -> dict[str, Any]:
    """A start with an explored action to a penalty state and a dropped unexplored one; a target."""
    return {
        "states": [
            {
                "id": 0,
                "kind": "start",
                "place": 0,
                "actions": [
                    {"direction": "a", "edge": "e01", "destination": 1, "failures": 0, "dropped": False},
                    {"direction": "b", "edge": None, "destination": None, "failures": 2, "dropped": True},
                ],
            },
            {
                "id": 1,
                "kind": "penalty",
                "place": 1,
                "actions": [
                    {"direction": None, "edge": None, "destination": None, "failures": 1, "dropped": False}
                ],
            },
            {"id": 2, "kind": "target", "place": 2, "actions": []},
        ]
    }


def test_valid_data_round_trips() -> None:
    data = valid_graph_data()
    assert DisassemblyGraph.from_dict(data).to_dict() == data


def edited(path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """:func:`valid_graph_data` with the entry at ``path`` (keys and indices from the top) set to
    ``value``, or deleted if ``value`` is ``DELETE``."""
    data = valid_graph_data()
    node: Any = data
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = copy.deepcopy(value)
    return data


DELETE = object()
A0 = ("states", 0, "actions", 0)
BAD_ENTRIES = [
    # a JSON string is not a boolean: bool("false") would read it as True
    (
        (*A0, "dropped"),
        "false",
        r"^graph: states\[0\]\.actions\[0\]\.dropped: 'false', expected true or false$",
    ),
    ((*A0, "dropped"), 1, r"states\[0\]\.actions\[0\]\.dropped: 1, expected true or false"),
    # Python counts booleans as integers
    (
        (*A0, "destination"),
        True,
        r"states\[0\]\.actions\[0\]\.destination: True, expected a state id in \[0, 3\)",
    ),
    ((*A0, "destination"), 1.0, r"states\[0\]\.actions\[0\]\.destination: 1\.0, expected a state id"),
    # one past the last state: an IndexError at the first replay of the edge
    ((*A0, "destination"), 3, r"states\[0\]\.actions\[0\]\.destination: 3, expected a state id in \[0, 3\)"),
    ((*A0, "failures"), True, r"states\[0\]\.actions\[0\]\.failures: True, expected a count >= 0"),
    (("states", 1, "id"), True, r"states\[1\]\.id: True, expected 1"),
    (("states", 0, "kind"), 5, r"states\[0\]\.kind: 5, expected one of start, decision, penalty, target"),
    (("states", 0, "kind"), "decision", r"states\[0\]\.kind: 'decision', expected 'start'"),
    (("states", 0, "place"), DELETE, r"states\[0\]: no 'place'"),
    (("states", 0, "actions"), None, r"states\[0\]\.actions: None, expected a list"),
    # a penalty state has exactly the back action
    (("states", 1, "actions"), [], r"states\[1\]\.actions: 0 actions, expected exactly one, the back action"),
    (
        ("states", 1, "actions", 0, "direction"),
        "a",
        r"states\[1\]\.actions\[0\]\.direction: 'a', expected null \(a penalty state's only action is back",
    ),
    (
        ("states", 1, "actions", 0, "destination"),
        0,
        r"states\[1\]\.actions\[0\]\.destination: 0, expected null",
    ),
    # ... and only a penalty state has it
    (
        (*A0, "direction"),
        None,
        r"states\[0\]\.actions\[0\]\.direction: null \(a back action\), expected a direction",
    ),
    (("states", 2, "actions"), [{"direction": "a"}], r"states\[2\]\.actions: 1 actions, expected none"),
    # explored means both an edge and a destination
    ((*A0, "edge"), None, r"states\[0\]\.actions\[0\]: destination without edge, expected both"),
    (("states", 0, "actions", 1, "edge"), "e0x", r"states\[0\]\.actions\[1\]: edge without destination"),
    ((*A0, "dropepd"), True, r"states\[0\]\.actions\[0\]: unknown key 'dropepd', expected among direction"),
    (("states", 2, "name"), "out", r"states\[2\]: unknown key 'name'"),
]


@pytest.mark.parametrize(
    ("path", "value", "match"),
    BAD_ENTRIES,
    ids=[f"{p[-1]}={'(deleted)' if v is DELETE else repr(v)}" for p, v, _ in BAD_ENTRIES],
)
def test_from_dict_refuses_bad_values_naming_key_and_expectation(
    path: tuple[Any, ...], value: Any, match: str
) -> None:
    with pytest.raises(InputError, match=match):
        DisassemblyGraph.from_dict(edited(path, value))


def test_decoder_errors_name_the_state_and_action() -> None:
    def decode_edge(d: Any) -> str:
        return str(d["cells"])  # a KeyError on a malformed edge

    def decode_place(p: Any) -> int:
        if not isinstance(p, int):
            raise InputError(f"place {p!r}: expected an integer")
        return p

    codec: Codec[int, str, str] = Codec(decode_edge=decode_edge, decode_place=decode_place)
    data = edited((*A0, "edge"), {"cells": "e01"})
    assert DisassemblyGraph.from_dict(data, codec).states[0].actions[0].edge == "e01"
    with pytest.raises(InputError, match=r"^graph: states\[0\]\.actions\[0\]\.edge: missing key 'cells'$"):
        DisassemblyGraph.from_dict(edited((*A0, "edge"), {"cell": "e01"}), codec)
    data["states"][2]["place"] = "x"
    with pytest.raises(InputError, match=r"^graph: states\[2\]\.place: place 'x': expected an integer$"):
        DisassemblyGraph.from_dict(data, codec)
    data = edited((*A0, "edge"), "e01")  # not a mapping: the decoder's TypeError
    with pytest.raises(InputError, match=r"^graph: states\[0\]\.actions\[0\]\.edge: string indices"):
        DisassemblyGraph.from_dict(data, codec)
