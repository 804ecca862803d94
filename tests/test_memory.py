"""Memory: a preset runs under a 2 GB limit of address space, and memory that cannot be
allocated ends a command with exit status 1 and a sentence naming what (or where), no
traceback."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import mujoco
import pytest

from harness.cli import main
from harness.compare import ladder
from harness.engines import mujoco_loop

ROOT = Path(__file__).parents[1]
LIMIT = 2 * 1024 ** 3  # bytes of address space: `prlimit --as=2147483648`
TINY = ROOT / "tests" / "data" / "memory_tiny.yaml"


def _limit_address_space():
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="address-space limits as on Linux")
def test_a_preset_runs_under_2_gb_of_address_space(tmp_path):
    """paper-fig4 on both engines with its recording and vehicle card (it ran under a
    1.6 GB limit, not under 1.3 GB; 0.45 GB resident; rerun's allocator alone reserved 1 GiB before
    ``harness.recording`` set ``MIMALLOC_ARENA_RESERVE``, which this process's setting
    must not hand down)."""
    env = {k: v for k, v in os.environ.items() if k != "MIMALLOC_ARENA_RESERVE"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    code = "import sys; from harness.cli import main; sys.exit(main())"
    done = subprocess.run([sys.executable, "-c", code, "run", "paper-fig4", "--out", str(tmp_path / "run"),
                           "--quiet"], capture_output=True, text=True, env=env, timeout=600,
                          preexec_fn=_limit_address_space)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "run" / "summary.json").exists() and (tmp_path / "run" / "run.rrd").exists()


def _cannot_allocate(*args, **kwargs):
    raise mujoco.FatalError("Could not allocate memory")


def _bare_memory_error(*args, **kwargs):
    raise MemoryError


@pytest.mark.parametrize(("where", "name", "raiser", "said"), [
    (mujoco_loop, "Batch", _cannot_allocate,
     "out of memory: could not allocate the MuJoCo engine's data of 1 simulation(s); "),
    (ladder, "ladder", _bare_memory_error,
     "out of memory in harness/runner.py:"),
])
def test_an_allocation_that_fails_is_exit_1_naming_it(where, name, raiser, said, monkeypatch, tmp_path, capsys):
    """MuJoCo's ``FatalError`` when its data cannot be allocated names what it was
    allocating; a ``MemoryError`` without words names the innermost line of the
    project's code it came through (``steps = ladder.ladder(runs)``)."""
    monkeypatch.setattr(where, name, raiser)
    status = main(["run", str(TINY), "--out", str(tmp_path / "run"), "--quiet", "--no-record"])
    err = capsys.readouterr().err
    assert status == 1
    assert err.startswith(f"lbcs-harness run: {said}"), err
    assert err.rstrip().endswith("lower the scenario's limits or allow the process more memory")
    if name == "ladder":
        assert "(run: steps = ladder.ladder(runs))" in err
    assert "Traceback" not in err


def test_mujoco_failures_other_than_allocation_pass_unchanged():
    import models

    with pytest.raises(mujoco.FatalError, match="something else"):
        with models.allocating("anything"):
            raise mujoco.FatalError("something else")
