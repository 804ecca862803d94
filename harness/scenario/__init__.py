"""Scenario files: YAML in, frozen typed objects out, every problem reported at once.

Modules, one job each: ``schema`` (the dataclasses: where a key is added), ``walk``
(types, ranges and unknown keys against the schema), ``generate`` (seeded obstacle and
landmark generators), ``checks`` (geometric checks), ``parse`` (the three passes
together), ``files`` (presets and YAML files), ``keys`` (dotted key paths and
``override``), ``limits`` (counts and costs against the scenario's ``limits`` section).

Loading goes in three passes:

1. ``files.load_yaml`` (a safe loader with bounded size, depth and alias expansion, and
   no duplicate keys; syntax errors carry their line number);
2. a schema walk over the dataclasses (unknown keys, types, finiteness, ranges),
   collecting every problem as ``ScenarioError.problems``;
3. generators for ``{generate: ...}`` lists, then geometric checks (starts and targets
   inside the workspace shrunk by r_V, outside obstacles, discs apart at start), run
   whenever the sections they need are valid, so that their problems are reported
   together with those of passes 1-2 (one ``ScenarioError`` with every problem).
"""

from harness.scenario.checks import geometry_problems, inside_obstacles
from harness.scenario.errors import ScenarioError
from harness.scenario.files import PRESETS, load, load_yaml, loads, preset_names, read_text
from harness.scenario.generate import generate_landmarks, generate_obstacles
from harness.scenario.keys import override, split_key
from harness.scenario.parse import parse
from harness.scenario.schema import (
    DEFAULT_REQUIREMENTS,
    Control,
    Gains,
    LandmarkGenerator,
    Lbcs,
    Limits,
    Obstacle,
    ObstacleGenerator,
    Physics,
    Requirement,
    Robot,
    Scenario,
    Simulation,
    Tyre,
    Validation,
    Vehicle,
)

__all__ = [
    "DEFAULT_REQUIREMENTS", "PRESETS", "Control", "Gains", "LandmarkGenerator", "Lbcs", "Limits", "Obstacle", "ObstacleGenerator",
    "Physics", "Requirement", "Robot", "Scenario", "ScenarioError", "Simulation", "Tyre", "Validation", "Vehicle",
    "generate_landmarks", "generate_obstacles", "geometry_problems", "inside_obstacles", "load",
    "load_yaml", "loads", "override", "parse", "preset_names", "read_text", "split_key",
]
