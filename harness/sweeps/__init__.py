"""Robustness studies (``lbcs-harness sweep``, ``harness.sweep``): one scenario run over
many variants of its parameters.

A study varies scenario keys (``physics.friction[0]``, ``physics.max_torque``,
``lbcs.gains.robots`` ...) over a grid or random draws, and the generated layout over
``seeds`` seeds; every variant is run on the scenario's engines and judged by its
``validation`` criteria (``harness.compare.validation.judge``).

Modules: ``spec`` (``--vary`` axes), ``plan`` (variants and ids), ``config`` (what runs,
by import path), ``tasks`` (one chunk), ``rows`` (result rows), ``store`` (parquet parts),
``executors`` (local pool, Ray), ``study`` (``sweep`` itself), ``report`` (report.md and
plots), ``extras`` (re-recording variants, bench helpers).

Speed: variants that share a layout (``harness.engines.mujoco.layout_key``) run together through
``run_batch`` in chunks; chunks run in a process pool (spawn), or as Ray
tasks with ``ray_address``.  The kinematic run depends on fewer keys than the MuJoCo run,
so it runs once per distinct kinematic-relevant variant (``kinematic_key``) and is shared.

Faults: every finished chunk is written to ``DIR/parts/part-NNNNNN.parquet`` and
``DIR/results.parquet`` is rewritten atomically, so a crash or kill loses no finished
variant; ``resume`` skips variants whose ``variant_id`` is already recorded.  A variant
that raises, blows up (``EngineRun.failure``) or has parameters the schema refuses is
recorded with its reason and the study goes on; an exception from ``run_batch`` falls
back to one-at-a-time runs for that chunk, and a worker process that dies is replaced
and its chunk retried one variant at a time.

Files (DIR): ``study.json`` (arguments and the base scenario), ``parts/``,
``results.parquet`` (one row per variant, columns in ``row_columns``), ``report.md`` and
PNG plots (``report``).
"""

from harness.sweeps.config import Engines
from harness.sweeps.executors import CHUNK_PER_CORE
from harness.sweeps.extras import record_variants, runs_agree, throughput
from harness.sweeps.plan import Plan, Variant, kinematic_key, plan, study_hash, variant_id
from harness.sweeps.rows import ROBOT_METRICS, result_row
from harness.sweeps.spec import Axis, parse_axes, parse_spec, parse_vary
from harness.sweeps.store import Store, read_results
from harness.sweeps.study import SCHEMA_VERSION, SweepResult, SweepStatus, chunk_size_for, sweep
from harness.sweeps.tasks import chunk_task, kinematic_task

__all__ = [
    "CHUNK_PER_CORE", "ROBOT_METRICS", "SCHEMA_VERSION", "Axis", "Engines", "Plan", "Store",
    "SweepResult", "SweepStatus", "Variant", "chunk_size_for", "chunk_task", "kinematic_key", "kinematic_task", "parse_axes",
    "parse_spec", "parse_vary", "plan", "read_results", "record_variants", "result_row",
    "runs_agree", "study_hash", "sweep", "throughput", "variant_id",
]
