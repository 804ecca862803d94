"""Faults around runs and studies: signals, two studies in one folder, a resume of another
study, a corrupt study.json, a killed run, a full disk, stale files, repeated names in
``validate``. Fake engines (defined here, named by ``Engines``) where the engines do not
matter; the kinematic engine on one-robot scenarios where they do."""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from harness import sweeps as sw
from harness.cli import main
from harness.engines.results import EngineRun, RobotOutcome
from harness.scenario import ScenarioError
from harness.sweeps import workers

ME = __name__
BLOCKING = sw.Engines(mujoco=ME, kinematic=f"{ME}:blocking_kinematic")
FAKE = sw.Engines(mujoco=ME, kinematic=f"{ME}:fake_kinematic")
ROOT = Path(__file__).parents[1]
TINY = {"name": "tiny", "seed": 3, "workspace": [30, 30],
        "robots": [{"start": [5, 5], "target": [12, 8], "speed": 1.0}],
        "simulation": {"duration": 4.0, "engines": ["kinematic"]}}
# A kinematic-only study whose stiff variants run until --timeout (tens of seconds).
STIFF = {**TINY, "name": "stiff", "lbcs": {"gains": {"convergence": [1e6, 1e6]}},
         "simulation": {"duration": 100.0, "engines": ["kinematic"]}}
ENTERED, RELEASE = threading.Event(), threading.Event()


def fake_kinematic(s):
    t = np.linspace(0.0, 1.0, 3)
    state = np.zeros((3, 1, 5))
    state[:, 0, :2] = s.robots[0].target
    outcome = RobotOutcome(selected_landmarks=[], reached_target=True, arrival_time=1.0, final_distance=0.0,
                           min_clearance=1.0)
    return EngineRun(engine="kinematic", t=t, state=state, lyapunov=np.zeros((3, 1)),
                     waypoint=-np.ones((3, 1), dtype=int), robots=[outcome])


def blocking_kinematic(s):
    ENTERED.set()
    assert RELEASE.wait(60), "never released"
    return fake_kinematic(s)


def layout_key(s):
    return "one"


def _cli(*args, cwd=None, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    code = "import sys; from harness.cli import main; sys.argv[0] = 'lbcs-harness'; sys.exit(main())"
    return subprocess.Popen([sys.executable, "-c", code, *map(str, args)], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _children(pid: int) -> dict[int, int]:
    """{child pid: its parent} for every process below ``pid`` (from /proc)."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    below, todo = {}, [pid]
    while todo:
        p = todo.pop()
        for child, parent in parents.items():
            if parent == p and child not in below:
                below[child] = p
                todo.append(child)
    return below


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has ended; its parent has not reaped it yet


def _write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


# ------------------------------------------------------------------------- signals


def _busy_sweep(tmp_path) -> tuple[subprocess.Popen, dict[int, int]]:
    """A sweep with 2 workers busy with long variants, and its processes then."""
    scenario = _write(tmp_path / "stiff.yaml", STIFF)
    proc = _cli("sweep", scenario, "--vary", "lbcs.gains.convergence[0]=1e6,2e6,3e6", "--out", tmp_path / "study",
                "--jobs", "2", "--quiet", "--timeout", "60")
    # 2 workers and the resource tracker, and the forkserver the workers fork from where
    # there is one (not a process the server runs while it starts, such as ldconfig)
    expected = 3 + (workers.start_method() == "forkserver")
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and len(_pool_processes(proc.pid)) < expected:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    time.sleep(1.0)  # the workers take their variants
    before = _children(proc.pid)
    assert len(before) >= expected, before
    return proc, before


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_ends_the_sweep_and_its_workers(sig, tmp_path):
    """Workers of a process pool busy with long variants: after the signal the sweep
    exits with 128 + the signal within 5 s and none of its processes is left."""
    proc, before = _busy_sweep(tmp_path)
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the sweep did not end within 5 s of the signal")
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err and f"interrupted ({signal.Signals(sig).name})" in err
    left = time.monotonic() + 5
    while time.monotonic() < left and any(_alive(p) for p in before):
        time.sleep(0.1)
    assert not [p for p in before if _alive(p)], "processes left behind"
    assert (tmp_path / "study" / "study.json").exists()


def test_a_killed_sweep_leaves_no_process_behind(tmp_path):
    """SIGKILL, which no handler sees: the workers end themselves (they watch the sweep's
    process), and with them the resource tracker and the forkserver, within 10 s."""
    proc, before = _busy_sweep(tmp_path)
    proc.kill()
    proc.wait()  # not its pipes: a process left behind would hold them open
    left = time.monotonic() + 10
    while time.monotonic() < left and any(_alive(p) for p in before):
        time.sleep(0.1)
    behind = _names(p for p in before if _alive(p))
    for p in [p for p in before if _alive(p)]:
        with contextlib.suppress(ProcessLookupError):
            os.kill(p, signal.SIGKILL)  # a failure leaves nothing running either
    proc.stdout.close()
    proc.stderr.close()
    assert not behind, "processes left behind"


def _pool_processes(pid: int) -> list[str]:
    """The multiprocessing processes below ``pid``: workers, tracker, forkserver."""
    return [n for n in _names(_children(pid)) if "multiprocessing" in n]


def _names(pids) -> list[str]:
    out = []
    for p in pids:
        try:
            out.append(Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace"))
        except OSError:  # the process ended between the listing and the read
            continue
    return out


def test_sigterm_ends_a_ray_sweep_and_its_cluster(tmp_path):
    """A sweep on a Ray cluster it started: once a task runs, SIGTERM ends the sweep
    (143) and every process of the cluster within 5 s."""
    pytest.importorskip("ray")
    scenario = _write(tmp_path / "stiff.yaml", STIFF)
    proc = _cli("sweep", scenario, "--vary", "lbcs.gains.convergence[0]=1e6,2e6", "--out", tmp_path / "study",
                "--ray", "local", "--quiet", "--timeout", "60")
    deadline = time.monotonic() + 150  # a cold Ray start on a loaded machine
    while not any(n.startswith("ray::kinematic_task") for n in _names(_children(proc.pid))):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no Ray task started"
        time.sleep(0.5)
    before = _children(proc.pid)
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the sweep did not end within 5 s of SIGTERM")
    assert proc.returncode == 143 and "interrupted (SIGTERM)" in err, err
    left = time.monotonic() + 5
    while time.monotonic() < left and any(_alive(p) for p in before):
        time.sleep(0.1)
    assert not _names(p for p in before if _alive(p)), "processes left behind"


# ----------------------------------------------------------------- study folders


def test_two_studies_into_one_folder(tmp_path):
    """While one study runs, a second into the same folder is refused (exit 2), and the
    first finishes with its own rows."""
    ENTERED.clear()
    RELEASE.clear()
    first: dict = {}
    vary = [("physics.friction[0]", "0.5,1")]
    thread = threading.Thread(target=lambda: first.setdefault(
        "result", sw.sweep(TINY, vary, out=tmp_path, jobs=1, engines=BLOCKING, report=False)))
    thread.start()
    try:
        assert ENTERED.wait(30)
        with pytest.raises(ScenarioError, match="another study is running into this folder"):
            sw.sweep(TINY, [("physics.max_torque", "50,60")], out=tmp_path, jobs=1, engines=FAKE)
        other = _write(tmp_path.parent / f"{tmp_path.name}-other.yaml", TINY)
        assert main(["sweep", str(other), "--vary", "physics.max_torque=50,60", "--out", str(tmp_path)]) == 2
    finally:
        RELEASE.set()
        thread.join(60)
    assert first["result"].total == 2
    rows = pq.read_table(tmp_path / "results.parquet").to_pylist()
    assert sorted(r["physics.friction[0]"] for r in rows) == [0.5, 1.0] and "physics.max_torque" not in rows[0]
    sw.sweep(TINY, vary, out=tmp_path, jobs=1, engines=FAKE, resume=True, report=False)  # the lock is free again


def test_a_finished_study_leaves_no_lock(tmp_path):
    """Into a new folder and into one that exists: the study's files, no ``.lock``."""
    vary = [("physics.friction[0]", "0.5,1")]
    for out in (tmp_path / "new", tmp_path):
        sw.sweep(TINY, vary, out=out, jobs=1, engines=FAKE, report=False)
        names = [p.name for p in out.iterdir()]
        assert "results.parquet" in names and ".lock" not in names


@pytest.mark.parametrize("successor", [False, True])
def test_a_study_that_opened_the_lock_of_one_that_ended_takes_the_new_one(successor, tmp_path, monkeypatch):
    """Studies racing into one folder: B opens ``.lock``; A takes it, runs and ends
    (removing the file while it holds it); B then locks the removed file, which nothing
    holds. B must lock the folder's ``.lock`` anew: without a successor it gets it, and
    C, coming next, is refused; where D took the new ``.lock`` before B locked, B is
    refused. A B that kept the removed file's lock would run beside C or D."""
    from harness.sweeps import folder

    real, raced, held = folder.fcntl.flock, [], contextlib.ExitStack()

    def flock(fd, op):
        if not raced:  # B's first lock: A begins and ends before it (and D begins)
            raced.append(fd)
            with folder.study_lock(tmp_path):
                pass
            assert not (tmp_path / ".lock").exists()
            if successor:
                held.enter_context(folder.study_lock(tmp_path))
        return real(fd, op)

    monkeypatch.setattr(folder.fcntl, "flock", flock)
    with held:
        if successor:
            with pytest.raises(ScenarioError, match="another study is running into this folder"):
                with folder.study_lock(tmp_path):  # B
                    pass
            assert raced and (tmp_path / ".lock").exists()  # D's
        else:
            with folder.study_lock(tmp_path):  # B
                assert raced and (tmp_path / ".lock").read_text() == f"{os.getpid()}\n"
                with pytest.raises(ScenarioError, match="another study is running into this folder"):
                    with folder.study_lock(tmp_path):  # C
                        pass
    assert not (tmp_path / ".lock").exists()


def test_resume_refuses_another_study(tmp_path):
    vary = [("physics.friction[0]", "0.5,1")]
    sw.sweep(TINY, vary, out=tmp_path, jobs=1, engines=FAKE, report=False)
    cases = [
        ({"vary": [("physics.max_torque", "50,60")]}, "--vary physics.friction[0]=0.5,1, found --vary physics.max_torque"),
        ({"vary": [("physics.friction[0]", "0.5,0.7")]}, "found --vary physics.friction[0]=0.5,0.7"),
        ({"mode": "random", "samples": 2}, "--mode grid, found --mode random"),
        ({"sample_seed": 4}, "--sample-seed 0, found --sample-seed 4"),
    ]
    for change, words in cases:
        args = {"vary": vary, **change}
        with pytest.raises(ScenarioError, match="--resume") as info:
            sw.sweep(TINY, out=tmp_path, jobs=1, engines=FAKE, resume=True, report=False, **args)
        assert words in info.value.problems[0], info.value.problems
    assert len(pq.read_table(tmp_path / "results.parquet")) == 2  # nothing foreign merged
    gen = {**TINY, "obstacles": {"generate": {"count": 1, "max_semi_axes": [1.5, 1.5]}}}
    sw.sweep(gen, vary, out=tmp_path / "grow", jobs=1, engines=FAKE, report=False)
    grown = sw.sweep(gen, vary, seeds=2, out=tmp_path / "grow", jobs=1, engines=FAKE, resume=True, report=False)
    assert (grown.total, grown.ran) == (4, 2)  # more seeds extend the study


@pytest.mark.parametrize("text", [
    "{not json", "[1, 2]", '{"schema": 1}',
    # every key, but a value of the wrong type (a TypeError or ValueError once)
    {"vary": 7}, {"vary": [["physics.friction[0]"]]}, {"vary": [[1, "0.5,1"]]}, {"vary": "physics"},
    {"seeds": 0}, {"seeds": "1"}, {"seeds": True}, {"samples": 1.5}, {"samples": 0}, {"mode": "spiral"},
    {"mode": ["grid"]}, {"sample_seed": None}, {"scenario_hash": 5},
], ids=repr)
def test_corrupt_study_json_is_a_clear_error(text, tmp_path):
    vary = [("physics.friction[0]", "0.5,1")]
    sw.sweep(TINY, vary, out=tmp_path, jobs=1, engines=FAKE, report=False)
    study = tmp_path / "study.json"
    if isinstance(text, dict):  # the study's own definition with one value changed
        text = json.dumps({**json.loads(study.read_text()), **text})
    study.write_text(text)
    with pytest.raises(ScenarioError, match="study.json: not a study definition"):
        sw.sweep(TINY, vary, out=tmp_path, jobs=1, engines=FAKE, resume=True)


# ------------------------------------------------------------------- run folders


def test_killed_run_leaves_no_summary(tmp_path):
    """A run into a folder of an earlier run: once the new run has begun, the folder has no
    summary.json until the run ends; killed then, it stays without one."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # as an earlier, complete run left it
    proc = _cli("run", _write(tmp_path / "stiff.yaml", STIFF), "--out", out, "--quiet", "--no-record")
    deadline = time.monotonic() + 60
    while (out / "summary.json").exists() and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    assert not (out / "summary.json").exists()


RUN_FILES = ["kinematic.parquet", "paths.png", "report.md", "report.txt", "summary.json"]  # of TINY, --no-record


def _run_tiny(tmp_path, out, capsys, *extra) -> tuple[int, str, str]:
    status = main(["run", str(_write(tmp_path / "tiny.yaml", TINY)), "--out", str(out), "--quiet", *extra])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_rerun_replaces_the_folder_whole_and_says_so(tmp_path, capsys):
    """A run into the folder of an earlier run (complete: its summary.json): everything
    in it goes, the earlier run's screenshots/ and files this run does not write (run.rrd
    with --no-record) too, and the run says what it removed."""
    out = tmp_path / "run"
    assert _run_tiny(tmp_path, out, capsys)[0] == 0
    (out / "screenshots").mkdir()
    (out / "screenshots" / "map.png").write_bytes(b"png")
    (out / "notes.txt").write_text("beside a complete run")
    status, stdout, _ = _run_tiny(tmp_path, out, capsys, "--no-record")
    assert status == 0
    assert sorted(p.name for p in out.iterdir()) == RUN_FILES
    assert f"run folder: {out} (replaced whole: " in stdout
    assert "summary.json, screenshots/, kinematic.parquet, notes.txt and 4 more of the previous run removed)" in stdout


def test_rerun_after_a_killed_run_replaces_its_files(tmp_path, capsys):
    """A run killed before its summary leaves run files and temporary files only: the
    folder is a run folder still, and replaced."""
    out = tmp_path / "run"
    out.mkdir()
    for stale in ("mujoco.parquet", "run.rrd", ".kinematic.999.part.parquet"):
        (out / stale).write_text("stale")
    assert _run_tiny(tmp_path, out, capsys, "--no-record")[0] == 0
    assert sorted(p.name for p in out.iterdir()) == RUN_FILES


@pytest.mark.parametrize("strangers", [["README.md", "src/"], ["kinematic.parquet", "notes.txt"],
                                       ["summary.json", "thesis.tex"], [".notes.1.part.txt"]])
def test_run_refuses_a_folder_that_is_not_a_run_folder(strangers, tmp_path, capsys):
    """``--out .`` in a project, ``--out ~``: a folder with anything no run wrote and no
    run's summary.json (a summary.json of something else: not a run's) is refused, exit 2
    naming --out and what is in the way, and left as it was."""
    out = tmp_path / "mine"
    out.mkdir()
    for name in strangers:
        if name.endswith("/"):
            (out / name).mkdir()
        else:
            (out / name).write_text('{"name": "not a run"}')
    before = sorted(p.name for p in out.iterdir())
    status, stdout, err = _run_tiny(tmp_path, out, capsys, "--no-record")
    assert status == 2 and stdout == ""
    assert err.startswith(f"lbcs-harness run: --out {out} holds ")
    named = [n.rstrip("/") for n in strangers if n not in ("kinematic.parquet", "summary.json")]
    assert all(n in err for n in named), err
    assert "which no run wrote" in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == before


def _limit_file_size(size: int):
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))

    return limit


@pytest.mark.parametrize(("record", "size", "name"), [(False, 5_000, "kinematic.parquet"),
                                                     (True, 150_000, "run.rrd")])
def test_full_disk_is_exit_1_naming_the_file(record, size, name, tmp_path):
    """Files may grow to ``size`` bytes only (as on a disk that fills): the first larger
    file fails (kinematic.parquet, about 15 kB, from pyarrow; run.rrd, about 300 kB, from
    rerun's writer thread, after paths.png of about 55 kB), exit 1 with its path, and the
    folder has no summary.json."""
    out = tmp_path / "run"
    args = ["run", _write(tmp_path / "tiny.yaml", TINY), "--out", out, "--quiet"]
    proc = _cli(*args, *([] if record else ["--no-record"]), preexec_fn=_limit_file_size(size))
    _, err = proc.communicate(timeout=300)  # a hang, not a slow machine: runs take ~20 s idle, 120+ s under load
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    assert f"lbcs-harness run: cannot write {out / name}: " in err
    assert not (out / "summary.json").exists() and not list(out.glob(".*.part.*"))


# --------------------------------------------------------------------- validate


def test_validate_same_names_get_their_own_suites_and_folders(tmp_path, capsys):
    passing = _write(tmp_path / "a.yaml", {**TINY, "simulation": {"duration": 30.0, "engines": ["kinematic"]}})
    failing = _write(tmp_path / "b.yaml", {**TINY, "simulation": {"duration": 1.0, "engines": ["kinematic"]}})
    junit = tmp_path / "junit.xml"
    status = main(["validate", str(failing), str(passing), "--junit", str(junit), "--out", str(tmp_path / "v"),
                   "--no-record"])
    capsys.readouterr()
    assert status == 1
    suites = ElementTree.parse(junit).getroot().findall("testsuite")
    assert [s.get("name") for s in suites] == ["tiny", "tiny-2"]
    assert [int(s.get("failures")) > 0 for s in suites] == [True, False]  # the failing one came first
    assert (tmp_path / "v" / "tiny" / "summary.json").exists() and (tmp_path / "v" / "tiny-2" / "summary.json").exists()
