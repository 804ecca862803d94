"""Starting and finding a rerun viewer for live streams, with clear failures.

``rr.spawn`` looks for ``rerun`` on PATH (not in an unactivated virtual environment's
``bin/``) and, without a display, can wait for a viewer that never comes up. Here the
viewer is looked for beside the running interpreter first, a missing display is
detected before anything starts, and readiness (its port accepting connections) is
awaited for a bounded time. Every failure raises ``ViewerUnavailable`` with a sentence
that says what to do.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlsplit

DEFAULT_PORT = 9876  # rerun's, where a viewer started by hand listens (on every interface)
LOOPBACK = "127.0.0.1"
START_TIMEOUT = 20.0  # s: a viewer on a desktop is listening within a few seconds


class ViewerUnavailable(RuntimeError):
    """No viewer to stream to: the message says why and what to do."""


def viewer_url(port: int = DEFAULT_PORT, host: str = LOOPBACK) -> str:
    """The gRPC URL of a rerun viewer at ``host``:``port``."""
    return f"rerun+http://{host}:{port}/proxy"


def find_viewer() -> Path:
    """The ``rerun`` executable beside ``sys.executable`` (a virtual environment's
    ``bin/``, activated or not), else the one on PATH."""
    name = "rerun.exe" if sys.platform == "win32" else "rerun"
    beside = Path(sys.executable).parent / name  # not resolved: a venv's python is a link
    if beside.is_file() and os.access(beside, os.X_OK):
        return beside
    found = shutil.which(name)
    if found:
        return Path(found)
    raise ViewerUnavailable(
        f"no rerun viewer found (looked for {beside} and on PATH); install the rerun-sdk "
        "package into this environment, or open the recording later"
    )


def _viewer_hint() -> str:
    try:
        return str(find_viewer())
    except ViewerUnavailable:
        return "rerun"


def display_problem(environ=None, platform: str | None = None) -> str | None:
    """Why a window cannot open here (None when it can, as far as can be told); the
    environment and platform default to this process's."""
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if platform.startswith("linux") and not (environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")):
        return "no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
    return None


def address(url: str | None) -> tuple[str, int]:
    """(host, port) of a viewer URL such as ``rerun+http://127.0.0.1:9876/proxy``."""
    parts = urlsplit(url or viewer_url())
    if not parts.scheme.startswith("rerun") or not parts.hostname:
        raise ViewerUnavailable(
            f"{url!r} is not a rerun viewer URL, expected one such as {viewer_url()}"
        )
    return parts.hostname, parts.port or DEFAULT_PORT


def listening(host: str, port: int, timeout: float = 1.0) -> bool:
    """True when something accepts TCP connections at ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def check_listening(url: str | None) -> str:
    """The URL of a viewer that is listening; ``ViewerUnavailable`` when none is."""
    host, port = address(url)
    resolved = url or viewer_url(port, host)
    if not listening(host, port):
        raise ViewerUnavailable(
            f"no rerun viewer is listening at {resolved}; start one first ({_viewer_hint()}), "
            "or use --spawn"
        )
    return resolved


def free_loopback_port() -> int:
    """A TCP port free on the loopback interface now (the system's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def spawn_viewer(port: int | None = None, timeout: float = START_TIMEOUT, executable: Path | None = None,
                 environ=None, platform: str | None = None) -> str:
    """Start a viewer of its own, listening on the loopback interface only, on ``port``
    (default: a free one; rerun's default, 9876 on every interface, would take in any
    stream sent to the default URL by another process on the machine), and return its
    URL once it accepts connections. The viewer runs on after this process ends.

    ``ViewerUnavailable`` when there is no display, no executable, the port is taken, the
    viewer exits, or it is not listening after ``timeout`` seconds (then it is stopped)."""
    environ = os.environ if environ is None else environ
    problem = display_problem(environ, platform)
    if problem:
        raise ViewerUnavailable(f"cannot start a rerun viewer: {problem}; open the recording later")
    port = free_loopback_port() if port is None else port
    if listening(LOOPBACK, port):
        raise ViewerUnavailable(f"cannot start a rerun viewer on port {port}: something is listening there")
    exe = executable or find_viewer()
    cmd = [str(exe), "--bind", LOOPBACK, "--port", str(port), "--expect-data-soon", "--hide-welcome-screen"]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env={**environ, "RERUN_APP_ONLY": "true"})
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise ViewerUnavailable(f"the rerun viewer ({exe}) exited with status {proc.returncode} before listening")
        if listening(LOOPBACK, port, timeout=0.2):
            return viewer_url(port)
        time.sleep(0.1)
    proc.kill()
    proc.wait()
    raise ViewerUnavailable(
        f"the rerun viewer ({exe}) was not listening on port {port} after {timeout:g} s and was stopped"
    )
