"""Hostile input: every case of ``tests/data/hostile`` run as ``lbcs-harness`` in a
subprocess under a 1 GiB data limit (``RLIMIT_DATA``: the heap and every private
mapping) and a CPU-time limit, each ending with its expected exit status and text,
without a traceback, within its output size and with a peak resident size under 1 GiB.

The cases run two at a time (CI has 2 cores) in one fixture; each is its own test."""

from __future__ import annotations

import concurrent.futures as cf
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

HOSTILE = Path(__file__).parent / "data" / "hostile"
CASES = sorted(HOSTILE.glob("*.yaml"))
MEMORY = 1 << 30  # bytes: the bound of every case
CPU_SECONDS = 60  # generous on a loaded 2-core machine; the slowest case needs about 5 s of CPU
WALL_SECONDS = 120  # a case past this counts as a hang
# The child reports its peak resident size (kB, Linux) and CPU seconds to the file LBCS_PEAK.
PRELUDE = """
import atexit, os, resource, sys
def peak():
    use = resource.getrusage(resource.RUSAGE_SELF)
    open(os.environ["LBCS_PEAK"], "w").write(f"{use.ru_maxrss} {use.ru_utime + use.ru_stime:.2f}")
atexit.register(peak)
sys.argv = ["lbcs-harness", *sys.argv[1:]]
from harness.cli import main
sys.exit(main())
"""


def header(path: Path, key: str) -> list[str]:
    prefix = f"# {key}:"
    return [line[len(prefix):].strip() for line in path.read_text().splitlines() if line.startswith(prefix)]


def _limits():
    resource.setrlimit(resource.RLIMIT_DATA, (MEMORY, MEMORY))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_SECONDS, CPU_SECONDS))


def run_case(path: Path, scratch: Path) -> dict:
    scratch.mkdir(parents=True)
    fifo, big = scratch / "pipe.yaml", scratch / "big.yaml"
    os.mkfifo(fifo)
    with open(big, "wb") as f:
        f.truncate(2 << 20)  # sparse: 2 MiB that cost no disk
    (args,) = header(path, "args")
    argv = [a.format(file=path, out=scratch / "out", dir=scratch, fifo=fifo, big=big) for a in args.split()]
    peak = scratch / "peak"
    env = {**os.environ, "LBCS_PEAK": str(peak), "RERUN": "off", "PYTHONWARNINGS": "ignore"}
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).parents[1]), env.get("PYTHONPATH", "")])
    started = time.perf_counter()
    try:
        res = subprocess.run([sys.executable, "-c", PRELUDE, *argv], capture_output=True, text=True,
                             timeout=WALL_SECONDS, preexec_fn=_limits, env=env, cwd=scratch)
        status, out, err = res.returncode, res.stdout, res.stderr
    except subprocess.TimeoutExpired as hang:
        status, out, err = "hung", str(hang.stdout or ""), str(hang.stderr or "")
    kb, cpu = peak.read_text().split() if peak.exists() else (None, None)
    return {"status": status, "stdout": out, "stderr": err, "peak_kb": kb and int(kb), "cpu": cpu,
            "wall": time.perf_counter() - started}


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        futures = {p.stem: pool.submit(run_case, p, root / p.stem) for p in CASES}
        return {name: f.result() for name, f in futures.items()}


def test_every_class_has_cases():
    assert len(CASES) >= 30
    for path in CASES:
        assert len(header(path, "args")) == 1 and len(header(path, "exit")) == 1, path.name
        assert header(path, "expect"), f"{path.name}: a case names what it expects"


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_hostile_case(path, outcomes):
    got = outcomes[path.stem]
    text = got["stdout"] + got["stderr"]
    assert got["status"] != "hung", f"{path.name} ran past {WALL_SECONDS} s"
    assert got["status"] == int(header(path, "exit")[0]), f"{path.name}: exit {got['status']}\n{text[-3000:]}"
    assert "Traceback" not in text, text[-3000:]
    for expected in header(path, "expect"):
        assert expected in text, f"{expected!r} not in:\n{text[-3000:]}"
    most = int((header(path, "max-output") or ["4000"])[0])
    assert len(got["stderr"]) <= most, f"{len(got['stderr'])} characters on stderr"
    assert got["peak_kb"] is not None and got["peak_kb"] * 1024 < MEMORY, got["peak_kb"]
