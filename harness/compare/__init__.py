"""How runs are judged: ``metrics`` (how far two engines' runs differ), ``validation``
(criteria, verdicts, JUnit) and ``report`` (report.txt and paths.png).
"""

