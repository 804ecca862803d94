"""Signal Temporal Logic: formulas over a run's signals and their robustness.

``syntax`` parses a formula's text into a tree (RTAMT's discrete-time STL: bounded and
unbounded ``always``, ``eventually``, ``until``, boolean connectives, comparisons and
arithmetic); ``robustness`` evaluates a tree on sampled signals with the standard
quantitative semantics, the instant that decides the value, and the value so far. This
room knows nothing of scenarios or engines: names mean what the caller says.
"""

from harness.stl.robustness import Robustness, bounds, evaluate, so_far, trace
from harness.stl.syntax import Formula, FormulaError, NameKind, Names, Node, parse

__all__ = ["Formula", "FormulaError", "NameKind", "Names", "Node", "Robustness", "bounds", "evaluate", "parse",
           "so_far", "trace"]
