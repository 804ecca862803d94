"""The one error a scenario raises: every problem, one line each."""

from __future__ import annotations

from harness.scenario.walk import shown

# More lines than this help nobody and cost output: the rest are counted.
MAX_REPORTED = 50
MAX_SOURCE = 200  # characters of a source (a file's path) shown in each line


def printable(text: str) -> str:
    """``text`` with each character that is not printable (a control character, a line
    break, a lone surrogate) written as its escape (``\\x07``, ``\\n``): one line that a
    terminal, a log or an XML file takes as it is."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ScenarioError(ValueError):
    """A scenario that cannot run; ``problems`` holds one line per problem. The source is
    shown escaped and cut (``shown``) where it is not a short printable name, and every
    problem is made one printable line (``printable``)."""

    def __init__(self, problems: list[str], source: str = "scenario"):
        self.problems = [printable(p) for p in problems]
        self.source = shown(str(source), MAX_SOURCE)
        super().__init__(f"{self.source}: " + "; ".join(self.problems[:MAX_REPORTED]))

    def report(self) -> str:
        """One line per problem, ``source: problem``; past ``MAX_REPORTED`` a count."""
        lines = [f"{self.source}: {p}" for p in self.problems[:MAX_REPORTED]]
        if len(self.problems) > MAX_REPORTED:
            lines.append(f"{self.source}: ... and {len(self.problems) - MAX_REPORTED} more problems")
        return "\n".join(lines)
