# mujoco.batch (Batch, SimulationError) wraps the compiled bindings: Any to the type checker.
from typing import Any

def __getattr__(name: str) -> Any: ...
