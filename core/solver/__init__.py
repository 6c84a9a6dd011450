"""The rig solver (thesis chapter 4, Algorithms 1-4).

``iter_solve`` is a generator yielding a :class:`Snapshot` after each stage of each iteration and
returning a :class:`SolveResult`; ``solve`` runs it to the end.
"""

from .loop import iter_solve, solve
from .result import STAGES, Snapshot, SolveResult

__all__ = ["STAGES", "SolveResult", "Snapshot", "iter_solve", "solve"]
