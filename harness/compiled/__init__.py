"""The controller compiled with numba: the same formulas as :mod:`lbcs.control`, in loops.

``lbcs`` (numpy) stays the one reference definition; :mod:`harness.compiled.controller`
writes L_i (9), its gradient and the controls (10) again as ``@njit`` kernels, tested equal
to it (``tests/test_compiled.py``), for the engines' hot loops. numba is an optional
dependency (the ``fast`` extra): without it, or with the environment variable
``LBCS_HARNESS_COMPILED=0``, :func:`available` is False and the engines use the numpy
reference. Import :mod:`harness.compiled.controller` only when :func:`available` says so
(it imports numba, and compiles on first use or loads numba's on-disk cache).
"""

from __future__ import annotations

import os

#: Set to ``"0"`` to force the numpy reference path even where numba is installed.
ENV = "LBCS_HARNESS_COMPILED"

_HAS_NUMBA: bool | None = None  # tried once


def available() -> bool:
    """True when numba can be imported and ``LBCS_HARNESS_COMPILED`` is not ``"0"``."""
    global _HAS_NUMBA
    if os.environ.get(ENV) == "0":
        return False
    if _HAS_NUMBA is None:
        try:  # an installed numba can still fail to import (e.g. built for another numpy)
            import numba  # noqa: F401
        except ImportError:
            _HAS_NUMBA = False
        else:
            _HAS_NUMBA = True
    return _HAS_NUMBA
