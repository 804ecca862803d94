"""Compiled kernels (numba, optional): placeholder until the controller branch lands."""

from __future__ import annotations

import importlib.util
import os


def available() -> bool:
    """Whether numba is installed and ``LBCS_HARNESS_COMPILED`` is not ``"0"``."""
    return os.environ.get("LBCS_HARNESS_COMPILED", "1") != "0" and importlib.util.find_spec("numba") is not None
