"""The one error a scenario raises: every problem, one line each."""

from __future__ import annotations

# More lines than this help nobody and cost output: the rest are counted.
MAX_REPORTED = 50


class ScenarioError(ValueError):
    """A scenario that cannot run; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str], source: str = "scenario"):
        self.problems = list(problems)
        self.source = source
        super().__init__(f"{source}: " + "; ".join(self.problems[:MAX_REPORTED]))

    def report(self) -> str:
        """One line per problem, ``source: problem``; past ``MAX_REPORTED`` a count."""
        lines = [f"{self.source}: {p}" for p in self.problems[:MAX_REPORTED]]
        if len(self.problems) > MAX_REPORTED:
            lines.append(f"{self.source}: ... and {len(self.problems) - MAX_REPORTED} more problems")
        return "\n".join(lines)
