# mujoco ships no type information for its compiled bindings (MjModel, MjData, MjSpec, the
# mjt* enums, mj_* functions): to the type checker every name of the package is Any.
from typing import Any

def __getattr__(name: str) -> Any: ...
