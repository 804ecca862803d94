"""MuJoCo's failures to allocate as ``MemoryError``.

MuJoCo reports memory it could not get (``mj_makeData``, a ``mujoco.batch.Batch``'s
simulations) as ``mujoco.FatalError("Could not allocate memory")``, which says neither
what was being allocated nor that it is memory to Python. ``allocating(what)`` turns it
into a ``MemoryError`` that names ``what``; any other ``FatalError`` passes unchanged.
"""

from __future__ import annotations

import contextlib

import mujoco


@contextlib.contextmanager
def allocating(what: str):
    """Run the block; MuJoCo's failure to allocate in it raises ``MemoryError("could not
    allocate <what>")`` (``what``: "the MuJoCo engine's data of 8 simulation(s)")."""
    try:
        yield
    except mujoco.FatalError as err:
        if "allocate" not in str(err).lower():
            raise
        raise MemoryError(f"could not allocate {what}") from None
