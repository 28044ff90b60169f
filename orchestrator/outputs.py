"""Output folders: a command never mixes its files with an earlier command's, nor with a running one's.

``claimed_folder`` (a context manager) takes an exclusive lock on the folder (``LOCK_NAME``, an advisory
``flock`` held for as long as the command writes), then calls ``prepare_output``. A second command into a
folder whose lock is held, with or without ``overwrite``, is refused (ScenarioError, exit code 2) naming the
holder (process id, command, start time). ``prepare_output``: a folder holding files a command writes
(``owned`` patterns) is refused unless ``overwrite`` is given, which removes those files first. A path that
is a file, cannot be created or cannot be written is refused with one line.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import ScenarioError

LOCK_NAME = ".cosim-lock"
#: What `cosim run` writes into its folder.
RUN_FILES = ("results.csv", "metadata.json", "metadata.json.partial", "*.png")


def writable_folder(folder: Path, option: str = "--out") -> Path:
    """``folder``, created if needed; ScenarioError if it is a file, cannot be created or written."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ScenarioError(f"{option} {folder}: is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ScenarioError(f"{option} {folder}: cannot be created: {error.strerror}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ScenarioError(f"{option} {folder}: is not writable")
    return folder


def writable_file(path: Path, option: str = "--out") -> Path:
    """``path`` as a file this command can write (its folder created if needed): ScenarioError in one line if
    it is a folder or cannot be created there (tried with a probe file, removed at once)."""
    path = Path(path)
    if path.is_dir():
        raise ScenarioError(f"{option} {path}: is a folder; give a file name")
    writable_folder(path.parent, option)
    probe = path.with_name(f".{path.name}.{os.getpid()}.probe")
    try:
        probe.open("w").close()
        probe.unlink()
    except OSError as error:
        raise ScenarioError(f"{option} {path}: cannot be written: {error.strerror}") from None
    return path


def earlier_files(folder: Path, owned: Iterable[str]) -> list[Path]:
    """The entries of ``folder`` matching the ``owned`` glob patterns, sorted."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted({p for pattern in owned for p in folder.glob(pattern)})


def prepare_output(folder: Path, owned: Iterable[str], overwrite: bool, option: str = "--out") -> Path:
    """A writable ``folder`` free of an earlier command's files (see the module docstring)."""
    owned = tuple(owned)
    folder = writable_folder(folder, option)
    earlier = earlier_files(folder, owned)
    if earlier and not overwrite:
        names = ", ".join(p.name for p in earlier[:4]) + (", ..." if len(earlier) > 4 else "")
        raise ScenarioError(f"{option} {folder} holds an earlier run ({names}): give another folder, "
                            "or --overwrite to replace it")
    for path in earlier:
        try:
            shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
        except OSError as error:
            raise ScenarioError(f"{option} {folder}: cannot remove the earlier {path.name}: {error.strerror}") from None
    return folder


@contextmanager
def claimed_folder(folder: Path, owned: Iterable[str], overwrite: bool, option: str = "--out") -> Iterator[Path]:
    """The folder, locked for this process and prepared (module docstring); the lock is released on exit."""
    with locked_folder(folder, option) as locked:
        yield prepare_output(locked, owned, overwrite, option)


@contextmanager
def locked_folder(folder: Path, option: str = "--out") -> Iterator[Path]:
    """The folder (created), under this process's exclusive lock until exit; ScenarioError naming the holder
    if another process holds it."""
    folder = writable_folder(folder, option)
    handle = open(folder / LOCK_NAME, "a+")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            raise ScenarioError(f"{option} {folder}: in use by another run ({_holder(handle.read())}); wait for it "
                                "to end or give another folder") from None
        handle.seek(0)
        handle.truncate()
        handle.write(json.dumps({"pid": os.getpid(), "command": " ".join(sys.argv) or "python",
                                 "started": time.strftime("%Y-%m-%d %H:%M:%S")}))
        handle.flush()
        yield folder
    finally:
        handle.close()  # releases the lock


def _holder(text: str) -> str:
    try:
        holder = json.loads(text)
        return f"process {holder['pid']}, {holder['command']!r}, started {holder['started']}"
    except (ValueError, KeyError, TypeError):
        return "a process that has not said which"
