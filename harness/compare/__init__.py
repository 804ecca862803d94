"""How runs are judged: ``metrics`` (how far two engines' runs differ), ``validation``
(criteria, verdicts, JUnit), ``report`` (report.txt), ``plot`` (paths.png) and
``tables`` (the plain-text tables both the report and the terminal use).
"""
