"""Eq. 2 and Eq. 3 as pure functions, and the growing Q table."""

from __future__ import annotations

import numpy as np
import pytest

from takeapart.errors import InputError
from takeapart.learning.sarsa import QTable, epsilon_greedy, greedy_action, sarsa_update


def test_sarsa_update_is_eq_2() -> None:
    q, r, q_next, alpha, gamma = 1.5, -2.0, 4.0, 0.5, 0.9
    assert sarsa_update(q, r, q_next, alpha, gamma) == pytest.approx(q + alpha * (r + gamma * q_next - q))


def test_terminal_update_converges_to_the_reward() -> None:
    q = 0.0
    for _ in range(60):
        q = sarsa_update(q, 10.0, 0.0, 0.5, 0.9)  # at the target: Q += α (r − Q)
    assert q == pytest.approx(10.0)


def test_greedy_never_picks_a_worse_action_and_breaks_ties_uniformly() -> None:
    rng = np.random.default_rng(1)
    q = [1.0, 3.0, -2.0, 3.0, 3.0]
    picks = np.array([epsilon_greedy(q, 0.0, rng) for _ in range(3000)])
    assert set(picks.tolist()) == {1, 3, 4}
    counts = np.bincount(picks, minlength=5)[[1, 3, 4]]
    assert np.all(np.abs(counts - 1000) < 120)  # ~4.8 standard deviations of a binomial(3000, 1/3)


def test_epsilon_one_is_uniform_over_all_actions() -> None:
    rng = np.random.default_rng(2)
    picks = np.array([epsilon_greedy([0.0, 5.0, 1.0, 2.0], 1.0, rng) for _ in range(4000)])
    counts = np.bincount(picks, minlength=4)
    assert np.all(np.abs(counts - 1000) < 140)


def test_epsilon_explores_at_the_given_rate() -> None:
    rng = np.random.default_rng(3)
    n = 20000
    picks = np.array([epsilon_greedy([0.0, 9.0], 0.2, rng) for _ in range(n)])
    # The worse action is taken only by exploration, half of the time it explores.
    assert np.mean(picks == 0) == pytest.approx(0.1, abs=0.01)


def test_selection_is_reproducible_from_the_seed() -> None:
    def draws(seed: int) -> list[int]:
        rng = np.random.default_rng(seed)
        return [epsilon_greedy([0.0, 0.0, 0.0], 0.3, rng) for _ in range(50)]

    assert draws(7) == draws(7)
    assert draws(7) != draws(8)


@pytest.mark.parametrize("bad", [[], [[1.0, 2.0]]])
def test_selection_refuses_non_vectors(bad: list[object]) -> None:
    with pytest.raises(InputError, match="q_values"):
        greedy_action(bad, np.random.default_rng(0))  # type: ignore[arg-type]


def test_q_table_grows_with_zeros_and_round_trips() -> None:
    table = QTable()
    assert table.add_state(2) == 0
    assert table.add_state(0) == 1
    table.set(0, 1, 0.1 + 0.2)
    table.grow(0, 2)
    table.grow(1, 1)
    assert table.values(0).tolist() == [0.0, 0.1 + 0.2, 0.0, 0.0]
    assert table.values(1).tolist() == [0.0]
    back = QTable.from_dict(table.to_dict())
    assert back.to_dict() == table.to_dict()
    assert back.get(0, 1) == 0.1 + 0.2  # bit-exact


@pytest.mark.parametrize(
    "data", [None, {"values": 3}, {"values": [["a"]]}, {"values": [[float("nan")]]}, {"values": [[True]]}]
)
def test_q_table_refuses_bad_data(data: object) -> None:
    with pytest.raises(InputError, match="Q table"):
        QTable.from_dict(data)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (
            {"values": [[1.0]], "intial": 5.0},
            r"^Q table: unknown key 'intial', expected among values, initial$",
        ),
        ({"values": [], "initial": "5"}, r"^Q table: initial: '5', expected a finite number$"),
        ({"values": [[0.5], 3]}, r"^Q table: values\[1\]: 3, expected a list of finite numbers$"),
        ({"values": [[0.5, 1.0, True]]}, r"^Q table: values\[0\]\[2\]: True, expected a finite number$"),
    ],
)
def test_q_table_names_the_bad_entry_and_refuses_unknown_keys(data: object, match: str) -> None:
    # A misspelt 'initial' would silently give Q0 = 0 to every action a resumed learner adds.
    with pytest.raises(InputError, match=match):
        QTable.from_dict(data)
