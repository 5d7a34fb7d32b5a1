"""takeapart: a robot learns an assembly task by first learning to take the assembly apart.

Implements and extends Simonič, Žlajpah, Ude and Nemec, "Autonomous Learning of Assembly Tasks from the
Corresponding Disassembly Tasks" (IEEE-RAS Humanoids 2019). Layers, bottom up (architecture.md):
``primitives`` (DMPs, phase signals, frames), ``learning`` (graph, SARSA, Algorithm 1), ``control``
(Robot seam, impedance law, compliant explorer), ``assembly`` (reversal, force monitoring, ILC),
``worlds`` (grid maze, MuJoCo Panda scenes), ``tasks``/``skill`` (files), ``experiments``, ``cli``.
"""

from takeapart.errors import TakeapartError

__all__ = ["TakeapartError", "__version__"]
__version__ = "0.1.0"
