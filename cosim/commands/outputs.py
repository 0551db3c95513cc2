"""The files a command writes: each path checked before anything runs, each output written on its own.

`check_file(path, flag)` and `check_folder(path, flag)` raise a `UsageError` naming the flag unless the
path can be written now: the folder exists, the path is not a folder (or is one, for `--plots`), and a
probe can open it (an existing file is opened for appending and left as it was; a new one is created and
removed again). That catches a missing folder, a folder given as a file and a read-only place such as
`/proc`, before a flight or a study spends any time.

`Outputs` writes at the end: one `write` per output, each on its own, so that when one fails (a full disk)
the others are still written; `lines()` says where each went and what could not be written.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from cosim.errors import UsageError


def check_file(path: Path, flag: str) -> None:
    """A `UsageError` naming `flag` unless a file can be written at `path`."""
    parent = path.parent
    if path.is_dir():
        raise UsageError(f"{flag}: {path} is a folder, not a file")
    if not parent.is_dir():
        raise UsageError(f"{flag}: cannot write {path}: {_missing_or_not_a_folder(parent)}")
    try:
        if path.exists():
            os.close(os.open(path, os.O_WRONLY | os.O_APPEND | os.O_NONBLOCK))
        else:
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL))
            path.unlink()
    except OSError as exc:
        raise UsageError(f"{flag}: cannot write {path}: {exc.strerror or exc}") from None


def check_folder(path: Path, flag: str) -> None:
    """A `UsageError` naming `flag` unless `path` is, or can be made, a folder that files can be written in."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag}: {path} exists and is not a folder")
    existing = next(p for p in (path, *path.absolute().parents) if p.exists())
    if not existing.is_dir():
        raise UsageError(f"{flag}: cannot make {path}: {existing} is not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=existing, prefix=".cosim-probe-"):
            pass
    except OSError as exc:
        raise UsageError(f"{flag}: cannot write in {path}: {exc.strerror or exc}") from None


def _missing_or_not_a_folder(folder: Path) -> str:
    return f"{folder} is not a folder" if folder.exists() else f"folder {folder} does not exist"


@dataclass
class Outputs:
    """What a command wrote at the end: `went` lines (what, where) and `failed` lines (flag, path, why)."""

    went: list[tuple[str, str]] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)

    def add(self, what: str, where: str) -> None:
        """Record an output written elsewhere (the rerun recording, a viewer URL)."""
        self.went.append((what, where))

    def write(self, what: str, flag: str, path: Path, writer: Callable[[], object]) -> None:
        """Run `writer`, which writes `path`; an `OSError` is recorded under `flag`, not raised."""
        try:
            writer()
        except OSError as exc:
            self.fail(flag, path, exc.strerror or str(exc))
        else:
            self.went.append((what, str(path)))

    def fail(self, flag: str, path: Path, why: str) -> None:
        self.failed.append(f"{flag} {path}: {why}")

    def lines(self) -> list[str]:
        """'outputs:' and one line per output, then one line per output that could not be written."""
        if not (self.went or self.failed):
            return []
        width = max((len(what) for what, _ in self.went), default=0)
        lines = ["outputs:"] + [f"  {what:<{width}}  {where}" for what, where in self.went]
        return lines + [f"  NOT WRITTEN {failure}" for failure in self.failed]
