"""``lbcs-harness``: the command line. ``parser`` declares the commands and their
arguments, ``args`` checks arguments and handles signals, ``commands`` runs them (and,
with the progress display ``harness.progress``, is the only code that prints).

``console_main`` is the console script (``harness.cli:console_main`` in
``pyproject.toml``); ``python -m harness.cli`` runs it too.
"""

from harness.cli.commands import console_main, main

__all__ = ["console_main", "main"]
