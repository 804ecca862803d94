"""Failures to write an output, shared by the run folder, sweeps and recordings without
importing them (the command line catches these as exit status 1)."""

from __future__ import annotations

from pathlib import Path


class OutputError(RuntimeError):
    """An output could not be written: a file (a full disk) or a stream to a viewer."""


class WriteFailed(OutputError):
    """A file that could not be written (full disk, quota, a vanished folder)."""

    def __init__(self, path: Path, reason: str):
        self.path, self.reason = Path(path), reason
        super().__init__(f"cannot write {path}: {reason}")
