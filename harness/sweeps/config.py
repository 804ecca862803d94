"""What a study runs, named by import path (``module:function``) so that it travels to
spawned processes and Ray workers; tests point these at fakes."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Engines:
    """Where the work is done, as importable names (so that they travel to spawned
    processes and Ray workers); tests point these at fakes.

    ``mujoco``: a module with ``run_batch(variants, nthread)``, ``run_mujoco(s)`` and
    ``layout_key(s)``; ``kinematic`` and ``judge``: ``module:function``."""

    mujoco: str = "harness.engines.mujoco"
    kinematic: str = "harness.engines.kinematic:run_kinematic"
    judge: str = "harness.compare.validation:judge"
    compare: str = "harness.compare.metrics:compare"


def resolve(ref: str) -> Any:
    """The module ``ref`` names, or its function with ``module:function``."""
    module, _, name = ref.partition(":")
    mod = importlib.import_module(module)
    return getattr(mod, name) if name else mod


def error_text(err: BaseException) -> str:
    """``err`` as ``Type: message``, at most 500 characters."""
    text = f"{type(err).__name__}: {err}"
    return text if len(text) <= 500 else text[:497] + "..."
