"""Tabular SARSA over per-state action lists that grow during learning (paper Eqs. 2 and 3).

The maths are pure functions (:func:`epsilon_greedy`, :func:`greedy_action`, :func:`sarsa_update`);
:class:`QTable` only holds the values, one small array per state, because the number of actions of a
state becomes known only as the state is explored (paper Sec. II: "in general there is a different set
of actions for each state").
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from takeapart.errors import InputError
from takeapart.geometry import is_real

__all__ = ["QTable", "epsilon_greedy", "greedy_action", "sarsa_update"]


def _as_list(q_values: npt.ArrayLike) -> list[float]:
    q = q_values if isinstance(q_values, list) else np.asarray(q_values, dtype=np.float64).tolist()
    if not isinstance(q, list) or not q or isinstance(q[0], list):
        raise InputError(f"q_values: expected a non-empty 1-D array, got {q_values!r}")
    return q


def _uniform_index(n: int, rng: np.random.Generator) -> int:
    # ``Generator.integers`` costs about ten times ``random()`` per call, and this runs once per
    # decision; floor(n·u), u uniform in [0, 1), is exactly as uniform for any n of a few actions.
    return int(rng.random() * n)


def greedy_action(q_values: npt.ArrayLike, rng: np.random.Generator) -> int:
    """``argmax_a Q(s, a)`` (the first case of Eq. 3), ties broken uniformly at random.

    ``q_values`` has shape ``(n,)``, ``n >= 1``. Random tie-breaking matters: with Q₀ = 0 every fresh
    state is one big tie, and a fixed rule (always the first action) would bias exploration.
    """
    # A state has a handful of actions: plain Python is several times faster than numpy's per-call
    # overhead on arrays this small, and this is the learner's innermost step.
    return _greedy(_as_list(q_values), rng)


def _greedy(q: list[float], rng: np.random.Generator) -> int:
    best_value = max(q)
    best = [i for i, v in enumerate(q) if v == best_value]
    return best[0] if len(best) == 1 else best[_uniform_index(len(best), rng)]


def epsilon_greedy(q_values: npt.ArrayLike, epsilon: float, rng: np.random.Generator) -> int:
    """The ε-greedy policy of Eq. 3: a uniformly random action with probability ``epsilon``, else
    :func:`greedy_action`.

    ``q_values`` has shape ``(n,)``, ``n >= 1``; returns an index into it. The random action is drawn
    from all ``n`` actions (the greedy one included), as in Sutton and Barto.
    """
    q = _as_list(q_values)
    # Draw the coin only when it can matter, so that ε = 0 consumes no random numbers for it.
    if epsilon > 0.0 and rng.random() < epsilon:
        return _uniform_index(len(q), rng)
    return _greedy(q, rng)


def sarsa_update(q: float, reward: float, q_next: float, alpha: float, gamma: float) -> float:
    """One SARSA step, Eq. 2: ``Q(s_k, a_k) + α (r_k + γ Q(s_{k+1}, a_{k+1}) − Q(s_k, a_k))``.

    At a terminal state (the target) pass ``q_next = 0``, which gives ``Q + α (r − Q)`` (method.md §2).
    """
    return q + alpha * (reward + gamma * q_next - q)


class QTable:
    """Action values ``Q(s, a)``: one growing row per state, indexed by state id.

    A state's row grows with the initial value Q₀ (0 by default, the paper's) when its action list
    grows. Thin on purpose: the update and selection rules are the free functions of this module. Rows
    are Python lists of floats, not arrays, because they hold a handful of values that are read and
    written one at a time.
    """

    def __init__(self, initial: float = 0.0) -> None:
        self._rows: list[list[float]] = []
        self.initial = float(initial)
        """Q₀, the value of an action not yet updated."""

    def __len__(self) -> int:
        return len(self._rows)

    def add_state(self, n_actions: int) -> int:
        """Append a state with ``n_actions`` actions valued Q₀; return its id."""
        self._rows.append([self.initial] * n_actions)
        return len(self._rows) - 1

    def grow(self, state: int, n_new: int) -> None:
        """Append ``n_new`` actions valued Q₀ to ``state``."""
        self._rows[state].extend([self.initial] * n_new)

    def values(self, state: int) -> NDArray[np.float64]:
        """The values of every action of ``state``, shape ``(n_actions,)`` (a copy)."""
        return np.array(self._rows[state], dtype=np.float64)

    def row(self, state: int) -> list[float]:
        """The values of ``state`` as the table's own list (read it, do not modify it)."""
        return self._rows[state]

    def n_actions(self, state: int) -> int:
        return len(self._rows[state])

    def get(self, state: int, action: int) -> float:
        """``Q(state, action)``."""
        return self._rows[state][action]

    def set(self, state: int, action: int, value: float) -> None:
        """Set ``Q(state, action)``."""
        self._rows[state][action] = float(value)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (lists of floats) that :meth:`from_dict` restores exactly."""
        return {"values": [list(row) for row in self._rows], "initial": self.initial}

    @classmethod
    def from_dict(cls, data: Any) -> QTable:
        """Rebuild a table from :meth:`to_dict` output; raise :class:`InputError` on anything else."""
        if not isinstance(data, dict) or not isinstance(data.get("values"), list):
            raise InputError("Q table: expected a mapping with a list 'values'")
        for key in data:
            if key not in ("values", "initial"):
                raise InputError(f"Q table: unknown key {key!r}, expected among values, initial")
        initial = data.get("initial", 0.0)
        if not (is_real(initial) and math.isfinite(initial)):
            raise InputError(f"Q table: initial: {initial!r:.40}, expected a finite number")
        table = cls(initial)
        for i, row in enumerate(data["values"]):
            if not isinstance(row, list):
                raise InputError(f"Q table: values[{i}]: {row!r:.40}, expected a list of finite numbers")
            for j, v in enumerate(row):
                if not (is_real(v) and math.isfinite(v)):
                    raise InputError(f"Q table: values[{i}][{j}]: {v!r:.40}, expected a finite number")
            table._rows.append([float(v) for v in row])
        return table
