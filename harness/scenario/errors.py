"""The one error a scenario raises: every problem, one line each."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario that cannot run; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str], source: str = "scenario"):
        self.problems = list(problems)
        self.source = source
        super().__init__(f"{source}: " + "; ".join(self.problems))

    def report(self) -> str:
        return "\n".join(f"{self.source}: {p}" for p in self.problems)
