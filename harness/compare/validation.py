"""Judging a twin run against a scenario's ``validation`` criteria (for CI).

Defaults (``harness.scenario.Validation``): every robot reaches its target on every
engine, no collisions, MuJoCo clearance above ``min_clearance``, path deviation and
arrival-time difference within bounds, the same landmarks in the same order, and no
failure reason on any engine.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from xml.etree import ElementTree

from harness.compare.ladder import compare_pair
from harness.compare.requirements import RequirementResult
from harness.compare.tables import format_table
from harness.engines.results import EngineKind, EngineRun, Outcome
from harness.scenario import Scenario


@dataclass(frozen=True)
class Criterion:
    """One validation criterion: its name, the run's value, the limit and the verdict;
    ``outcome`` the class of the engine run it reports on where that run ended early
    (violated, error, timeout: JUnit writes an error case for the latter two); ``detail``
    says where it was decided (a requirement's robot and time)."""
    name: str
    actual: object
    limit: object
    passed: bool
    outcome: Outcome | None = None
    detail: str = ""

    def row(self) -> tuple[str, str, str, str]:
        """(name, actual, limit, pass/FAIL) as text, for a table."""
        return self.name, _fmt(self.actual), _fmt(self.limit), "pass" if self.passed else "FAIL"


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def judge(s: Scenario, runs: dict[str, EngineRun]) -> list[Criterion]:
    """The criteria of ``s.validation`` on ``runs``: per engine, then per pair of ``pairs``."""
    v = s.validation
    out: list[Criterion] = []
    for name, run in runs.items():
        out.append(Criterion(f"{name}: no failure", run.failure or "none", "none", run.failure is None,
                             outcome=run.end.outcome if run.failure is not None and run.end is not None else None))
        if v.require_reached:
            reached = sum(r.reached_target for r in run.robots)
            out.append(Criterion(f"{name}: robots reached target", reached, len(run.robots),
                                 reached == len(run.robots)))
        collisions = sum(r.collisions for r in run.robots)
        out.append(Criterion(f"{name}: collisions", collisions, f"<= {v.max_collisions}",
                             collisions <= v.max_collisions))
    if EngineKind.MUJOCO in runs:
        gap = min(r.min_clearance for r in runs[EngineKind.MUJOCO].robots)
        out.append(Criterion("mujoco: min clearance (m)", gap, f">= {v.min_clearance}", gap >= v.min_clearance))
    for lower, upper in v.pairs:
        if lower in runs and upper in runs:
            out += _pair_criteria(v, compare_pair(runs[lower], runs[upper]))
    return out


def requirement_criteria(results: Mapping[str, Mapping[str, RequirementResult]]) -> list[Criterion]:
    """One criterion per engine and requirement: its robustness against 0, with the robot
    and the time that decide it."""
    out = []
    for engine, by_name in results.items():
        for name, r in by_name.items():
            when = "no instant decides it" if r.time is None else f"robot {r.robot} at t = {r.time:.2f} s"
            out.append(Criterion(f"{engine}: requirement {name}", r.robustness, ">= 0", r.holds, detail=when))
    return out


#: an outcome class's rank when runs are combined: the first that applies names the whole
SEVERITY = (Outcome.ERROR, Outcome.TIMEOUT, Outcome.VIOLATED)


def engine_status(engine: str, run: EngineRun, criteria: Iterable[Criterion]) -> Outcome:
    """The outcome class of one engine's run: that of its end where it ended early (or went
    on after a safety exit), else passed when every criterion of this engine (named
    ``<engine>: ...``) holds, failed otherwise."""
    if run.status is not None:
        return run.status
    own = [c for c in criteria if c.name.startswith(f"{engine}: ")]
    return Outcome.PASSED if all(c.passed for c in own) else Outcome.FAILED


def run_status(runs: Mapping[str, EngineRun], criteria: Iterable[Criterion], raised: bool = False,
               complete: bool = True) -> Outcome:
    """The outcome class of a scenario's runs together: error when something ``raised``
    (or an engine's run is an error), else the worst early end of ``SEVERITY`` (error,
    timeout, violated), else passed when every criterion holds and every engine ran
    (``complete``), failed otherwise. Judged on how the runs ended and the criteria'
    verdicts, never on a criterion's name."""
    if raised:
        return Outcome.ERROR
    ends = {r.status for r in runs.values()}
    for outcome in SEVERITY:
        if outcome in ends:
            return outcome
    return Outcome.PASSED if complete and all(c.passed for c in criteria) else Outcome.FAILED


def _pair_criteria(v, step) -> list[Criterion]:
    """The deviation, arrival and landmark bounds on one pair's ``comparison.Step``; named
    without a prefix for kinematic -> mujoco, with the pair's name otherwise."""
    prefix = "" if (step.lower, step.upper) == ("kinematic", "mujoco") else f"{step.name}: "
    worst = step.worst("max_path_deviation")
    out = [Criterion(f"{prefix}max path deviation (m)", worst, f"<= {v.max_path_deviation}",
                     worst <= v.max_path_deviation)]
    mean = step.worst("mean_path_deviation")
    out.append(Criterion(f"{prefix}mean path deviation (m)", mean, f"<= {v.max_mean_path_deviation}",
                         mean <= v.max_mean_path_deviation))
    worst_dt = step.arrival_time_difference
    out.append(Criterion(
        f"{prefix}arrival time difference (s)", "n/a (a robot did not arrive)" if worst_dt is None else worst_dt,
        f"<= {v.max_arrival_time_difference}",
        worst_dt is not None and worst_dt <= v.max_arrival_time_difference,
    ))
    if v.require_same_landmarks:
        same = sum(r.same_landmarks for r in step.robots)
        out.append(Criterion(f"{prefix}same landmarks in same order", same, len(step.robots),
                             same == len(step.robots)))
    return out


def table(criteria: list[Criterion], title: str = "") -> str:
    """The criteria as a text table under ``title``."""
    return format_table(["criterion", "actual", "limit", "result"], [list(c.row()) for c in criteria], title)


#: the classes JUnit reports as errors (the software, the numerics, a time limit), not failures
_JUNIT_ERRORS = (Outcome.ERROR, Outcome.TIMEOUT)


def junit_xml(results: dict[str, list[Criterion]], times: dict[str, float] | None = None,
              errors: dict[str, str] | None = None) -> str:
    """JUnit XML: one test suite per scenario, one test case per criterion, each carrying
    its actual value and limit (as properties and as output, passed or not): a failed
    criterion is a failure, but an engine run that ended as an error or a timeout is an
    error case, and a ``violated`` one a failure whose message is its class and reason; a scenario
    that could not run (``errors``: name -> why, such as a file the loader refused) is a
    suite with one errored test case, so a CI reporter lists it. Every name, attribute and
    text is made XML-safe (``xml_safe``): a file name with a control character still gives
    a file that parses."""
    suites = ElementTree.Element("testsuites", name="lbcs-harness validate")
    for scenario, criteria in results.items():
        errored = sum(not c.passed and c.outcome in _JUNIT_ERRORS for c in criteria)
        failures = sum(not c.passed for c in criteria) - errored
        suite = ElementTree.SubElement(
            suites, "testsuite", name=scenario, tests=str(len(criteria)), failures=str(failures),
            errors=str(errored), time=f"{(times or {}).get(scenario, 0.0):.3f}",
        )
        for c in criteria:
            case = ElementTree.SubElement(suite, "testcase", classname=scenario, name=c.name)
            props = ElementTree.SubElement(case, "properties")
            for key, value in (("actual", c.actual), ("limit", c.limit)):
                ElementTree.SubElement(props, "property", name=key, value=_fmt(value))
            if c.detail:
                ElementTree.SubElement(props, "property", name="detail", value=c.detail)
            where = f" ({c.detail})" if c.detail else ""
            summary = f"{c.name}: actual {_fmt(c.actual)}, limit {_fmt(c.limit)}{where}"
            if not c.passed:
                tag = "error" if c.outcome in _JUNIT_ERRORS else "failure"
                message = (f"{c.outcome}: {_fmt(c.actual)}" if c.outcome is not None
                           else f"actual {_fmt(c.actual)}, limit {_fmt(c.limit)}{where}")
                ElementTree.SubElement(case, tag, message=message).text = summary
            ElementTree.SubElement(case, "system-out").text = summary
    for scenario, why in (errors or {}).items():
        suite = ElementTree.SubElement(suites, "testsuite", name=scenario, tests="1", failures="0", errors="1",
                                       time="0.000")
        case = ElementTree.SubElement(suite, "testcase", classname=scenario, name="scenario loads and runs")
        ElementTree.SubElement(case, "error", message=why.splitlines()[0] if why else "error").text = why
    _make_xml_safe(suites)
    ElementTree.indent(suites)
    return ElementTree.tostring(suites, encoding="unicode", xml_declaration=True) + "\n"


# Characters XML 1.0 does not allow in a document (not even as a character reference).
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_safe(text: str) -> str:
    """``text`` with every character XML 1.0 forbids (control characters but tab and line
    breaks, lone surrogates, U+FFFE, U+FFFF) written as a visible escape (``\\x1b``)."""
    return _NOT_XML.sub(lambda m: repr(m.group())[1:-1], text)


def _make_xml_safe(root: ElementTree.Element) -> None:
    """Every tag, attribute and text under ``root`` made ``xml_safe``, in place."""
    for el in root.iter():
        el.attrib = {xml_safe(k): xml_safe(v) for k, v in el.attrib.items()}
        if el.text is not None:
            el.text = xml_safe(el.text)
        if el.tail is not None:
            el.tail = xml_safe(el.tail)
