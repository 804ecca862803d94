"""The test session leaves nothing in the repository root: MuJoCo's ``MUJOCO_LOG.TXT``,
written into the current directory on a warning, lands in the session's working
directory (``working_directory`` in conftest.py), also from a process a test starts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco

ROOT = Path(__file__).parents[1]
LOG = "MUJOCO_LOG.TXT"
# a free body pushed by 1e30 N: its acceleration is "huge" (MuJoCo's warning threshold 1e10)
UNSTABLE = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
d = mujoco.MjData(m)
d.qfrc_applied[0] = 1e30
mujoco.mj_step(m, d)
assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 1
"""


def _state(path: Path):
    """What a log file is now: None when absent, else its size and modification time."""
    return (path.stat().st_size, path.stat().st_mtime_ns) if path.exists() else None


def test_mujoco_log_lands_in_the_session_folder_not_the_repository(working_directory):
    assert working_directory.resolve() != ROOT.resolve() and Path.cwd() == working_directory
    assert ROOT.resolve() not in working_directory.resolve().parents
    before = _state(ROOT / LOG)
    (working_directory / LOG).unlink(missing_ok=True)
    exec(compile(UNSTABLE, "unstable", "exec"), {"mujoco": mujoco})  # in this process
    assert (working_directory / LOG).exists()  # the warning does write a log: here
    (working_directory / LOG).unlink()
    done = subprocess.run([sys.executable, "-c", UNSTABLE], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert (working_directory / LOG).exists()  # a started process's log: here as well
    assert _state(ROOT / LOG) == before  # and none in the repository root
