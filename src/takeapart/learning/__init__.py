"""The upper level (paper Sec. II, Algorithm 1): SARSA over a graph of key states, written against the
:class:`~takeapart.learning.protocol.LowerLevel` seam and knowing nothing of grids or physics.

- :mod:`~takeapart.learning.protocol`: the seam (``LowerLevel``, ``Observation``, ``Transition``).
- :mod:`~takeapart.learning.graph`: the disassembly graph (``DisassemblyGraph``, ``KeyState``, ``Action``).
- :mod:`~takeapart.learning.sarsa`: Eq. 2 and Eq. 3 as pure functions, and the growing ``QTable``.
- :mod:`~takeapart.learning.hierarchical`: ``HierarchicalLearner`` (Algorithm 1) and ``LearningConfig``.
"""

from takeapart.learning.graph import Action, Codec, DisassemblyGraph, KeyState
from takeapart.learning.hierarchical import EpisodeStats, HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import LowerLevel, Observation, StateKind, Transition
from takeapart.learning.sarsa import QTable, epsilon_greedy, greedy_action, sarsa_update

__all__ = [
    "Action",
    "Codec",
    "DisassemblyGraph",
    "EpisodeStats",
    "HierarchicalLearner",
    "KeyState",
    "LearningConfig",
    "LowerLevel",
    "Observation",
    "QTable",
    "StateKind",
    "Transition",
    "epsilon_greedy",
    "greedy_action",
    "sarsa_update",
]
