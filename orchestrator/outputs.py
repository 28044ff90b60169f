"""Output folders: a command never mixes its files with an earlier command's.

``prepare_output`` is called before anything runs. A folder holding files a
command writes (``owned`` patterns) is refused (ScenarioError, exit code 2)
unless ``overwrite`` is given, which removes those files first. A path that is
a file, cannot be created or cannot be written is refused with one line.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterable
from pathlib import Path

from .errors import ScenarioError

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
