"""The disassembly graph: states in discovery order, action lists, matching by tolerance, plain data."""

from __future__ import annotations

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
            "destination",
        ),
        ({"states": [{"id": 0, "kind": "start", "place": 0, "actions": [{"failures": -1}]}]}, "failures"),
    ],
)
def test_from_dict_names_the_bad_entry(data: object, match: str) -> None:
    with pytest.raises(InputError, match=match):
        DisassemblyGraph.from_dict(data)
