"""Finding, starting and reaching a rerun viewer: every failure is a clear message, and
``run`` finishes and prints its report whatever the viewer does."""

from __future__ import annotations

import os
import re
import socket
import stat
import sys
import time

import pytest

from harness.cli import main
from harness.recording import viewer
from harness.recording.viewer import ViewerUnavailable


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fake_viewer(tmp_path, body: str):
    """An executable Python script standing in for ``rerun`` (gets ``--port N ...``)."""
    exe = tmp_path / "rerun"
    exe.write_text(f"#!{sys.executable}\nimport os, socket, sys, time\n"
                   f"port = int(sys.argv[sys.argv.index('--port') + 1])\n{body}\n")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


def test_viewer_is_found_beside_the_interpreter_before_path(tmp_path, monkeypatch):
    bin_dir = tmp_path / "venv" / "bin"
    bin_dir.mkdir(parents=True)
    exe = fake_viewer(bin_dir, "")
    monkeypatch.setattr(sys, "executable", str(bin_dir / "python"))
    monkeypatch.setenv("PATH", "")
    assert viewer.find_viewer() == exe


def test_no_viewer_anywhere_says_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "executable", str(tmp_path / "python"))
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(ViewerUnavailable, match=f"looked for {tmp_path / 'rerun'} and on PATH"):
        viewer.find_viewer()


def test_missing_display_is_detected_on_linux_only():
    assert "no display" in viewer.display_problem({}, "linux")
    assert viewer.display_problem({"DISPLAY": ":0"}, "linux") is None
    assert viewer.display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux") is None
    assert viewer.display_problem({}, "darwin") is None


def test_viewer_urls_are_read_for_host_and_port():
    assert viewer.address(None) == ("127.0.0.1", 9876)
    assert viewer.address("rerun+http://10.1.2.3:9000/proxy") == ("10.1.2.3", 9000)
    with pytest.raises(ViewerUnavailable, match="not a rerun viewer URL"):
        viewer.address("http://example.org")


def test_connect_needs_something_listening():
    port = free_port()
    url = viewer.viewer_url(port)
    with pytest.raises(ViewerUnavailable, match=re.escape(f"no rerun viewer is listening at {url}")):
        viewer.check_listening(url)
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", port))
        srv.listen()
        assert viewer.check_listening(url) == url


def test_spawn_without_display_starts_nothing(tmp_path):
    exe = fake_viewer(tmp_path, "open(os.path.join(os.path.dirname(sys.argv[0]), 'ran'), 'w').close()")
    with pytest.raises(ViewerUnavailable, match="no display"):
        viewer.spawn_viewer(free_port(), executable=exe, environ={}, platform="linux")
    assert not (tmp_path / "ran").exists()


def test_spawn_reports_a_viewer_that_exits(tmp_path):
    exe = fake_viewer(tmp_path, "sys.exit(1)")
    with pytest.raises(ViewerUnavailable, match="exited with status 1 before listening"):
        viewer.spawn_viewer(free_port(), timeout=10.0, executable=exe, environ={"DISPLAY": ":0"}, platform="linux")


def test_spawn_times_out_and_stops_a_viewer_that_never_listens(tmp_path):
    pid_file = tmp_path / "pid"
    exe = fake_viewer(tmp_path, f"open({str(pid_file)!r}, 'w').write(str(os.getpid()))\ntime.sleep(60)")
    started = time.monotonic()
    with pytest.raises(ViewerUnavailable, match="not listening on port .* after 1 s and was stopped"):
        viewer.spawn_viewer(free_port(), timeout=1.0, executable=exe, environ={"DISPLAY": ":0"}, platform="linux")
    assert time.monotonic() - started < 10.0  # 1 s of waiting plus the start of a Python process
    pid = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):  # stopped and reaped, not left behind
        os.kill(pid, 0)


def test_spawn_starts_its_own_viewer_on_a_free_loopback_port(tmp_path):
    """Without a port: one the system says is free, not rerun's default (which listens on
    every interface, so that another process's stream to the default URL lands there),
    and the viewer is told to listen on the loopback interface only."""
    argv_file = tmp_path / "argv"
    exe = fake_viewer(tmp_path, f"open({str(argv_file)!r}, 'w').write(' '.join(sys.argv[1:]))\n"
                                "s = socket.socket(); s.bind(('127.0.0.1', port)); s.listen()\n"
                                "s.settimeout(20); c, _ = s.accept(); c.close(); s.close()")
    url = viewer.spawn_viewer(timeout=20.0, executable=exe, environ={"DISPLAY": ":0"}, platform="linux")
    host, port = viewer.address(url)
    assert host == "127.0.0.1" and port != viewer.DEFAULT_PORT
    argv = argv_file.read_text().split()
    assert argv[argv.index("--bind") + 1] == "127.0.0.1" and argv[argv.index("--port") + 1] == str(port)


def test_spawn_never_takes_a_listening_port_for_its_viewer(tmp_path):
    """Something already listening on the port (another user's viewer) is not streamed
    to as if it were the viewer this run started: refused, and nothing started."""
    exe = fake_viewer(tmp_path, "open(os.path.join(os.path.dirname(sys.argv[0]), 'ran'), 'w').close()")
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen()
        port = srv.getsockname()[1]
        with pytest.raises(ViewerUnavailable, match=f"on port {port}: something is listening there"):
            viewer.spawn_viewer(port, executable=exe, environ={"DISPLAY": ":0"}, platform="linux")
    assert not (tmp_path / "ran").exists()


def test_spawn_returns_once_the_viewer_listens(tmp_path):
    # the fake listens, accepts the readiness probe and exits
    pid_file = tmp_path / "pid"
    exe = fake_viewer(tmp_path, f"open({str(pid_file)!r}, 'w').write(str(os.getpid()))\n"
                                "s = socket.socket(); s.bind(('127.0.0.1', port)); s.listen()\n"
                                "s.settimeout(20); c, _ = s.accept(); c.close(); s.close()")
    port = free_port()
    assert viewer.spawn_viewer(port, timeout=20.0, executable=exe, environ={"DISPLAY": ":0"},
                               platform="linux") == viewer.viewer_url(port)
    # the viewer is left running for its user; this fake one has exited: reap it here, so
    # that no other test's os.waitpid(-1) meets a child it did not start
    os.waitpid(int(pid_file.read_text()), 0)


TINY = "name: tiny\nworkspace: [30, 20]\nrobots: [{start: [5, 5], target: [12, 8]}]\nsimulation: {duration: 2}\n"


def test_run_connect_without_a_viewer_stops_before_running(tmp_path, capsys):
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(TINY)
    url = viewer.viewer_url(free_port())
    code = main(["run", str(scenario), "--engine", "kinematic", "--out", str(tmp_path / "out"), "--connect", url])
    err = capsys.readouterr().err
    assert code == 2
    assert f"--connect: no rerun viewer is listening at {url}" in err
    assert not (tmp_path / "out").exists()


def test_run_spawn_without_display_finishes_and_prints_the_report(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(viewer, "listening", lambda host, port, timeout=1.0: False)  # no viewer already there
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(TINY)
    out = tmp_path / "out"
    code = main(["run", str(scenario), "--engine", "kinematic", "--out", str(out), "--spawn"])
    captured = capsys.readouterr()
    assert code == 0
    assert "--spawn: cannot start a rerun viewer: no display" in captured.err
    assert "the run goes on without a viewer" in captured.err
    assert "# tiny: LbCS on kinematic" in captured.out and (out / "run.rrd").stat().st_size > 0


def test_a_recording_names_the_viewer_it_spawned(monkeypatch):
    """The sinks a recording reports (``RecordingResult.sinks``, its error messages) give
    the spawned viewer's own URL, then ``--connect``'s (None: rerun's default URL)."""
    from harness.recording import stream

    url = viewer.viewer_url(free_port())
    monkeypatch.setattr(stream, "spawn_viewer", lambda: url)
    assert stream._viewers(None, True) == [(f"spawned viewer {url}", url)]
    assert stream._viewers(True, True) == [(f"spawned viewer {url}", url),
                                           (f"viewer {viewer.viewer_url()}", None)]
    assert stream._viewers("rerun+http://127.0.0.1:9000/proxy", False) == [
        ("viewer rerun+http://127.0.0.1:9000/proxy", "rerun+http://127.0.0.1:9000/proxy")]
