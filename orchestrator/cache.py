"""Content-addressed extraction of .ssp and .fmu archives, shared by every run on the machine.

An archive is unpacked once into ``<cache>/<kind>/<sha256 of its bytes>/``
and reused by every later run, campaign worker and command; nothing is left in
the temporary folder. The folder appears atomically (unpacked beside it, then
renamed), so concurrent processes see a whole extraction or none. Entries not
used for ``PRUNE_AFTER_S`` beyond the newest ``KEEP_ENTRIES`` of a kind are
removed when a new one is added.

Cache folder: $COSIM_CACHE_DIR, else $XDG_CACHE_HOME/cosim-orchestrator, else
~/.cache/cosim-orchestrator.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
import zipfile
from pathlib import Path

from .errors import ScenarioError

KEEP_ENTRIES = 32
PRUNE_AFTER_S = 24 * 3600.0
_CHUNK = 1 << 20


def cache_root() -> Path:
    """The cache folder (see the module docstring)."""
    if os.environ.get("COSIM_CACHE_DIR"):
        return Path(os.environ["COSIM_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cosim-orchestrator"


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for chunk in iter(lambda: stream.read(_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def extracted(archive: Path, kind: str) -> Path:
    """The folder holding the unpacked ``archive`` (a zip file), unpacking it on first use.

    ``kind`` ('ssp', 'fmu') names the cache's sub-folder. A file that is not a
    zip archive raises ScenarioError naming it.
    """
    archive = Path(archive)
    try:
        digest = file_digest(archive)
    except OSError as error:
        raise ScenarioError(f"{archive}: cannot be read: {error.strerror}") from None
    shelf = cache_root() / kind
    target = shelf / digest[:32]
    if target.is_dir():
        os.utime(target)  # marks it used, for pruning
        return target
    try:
        shelf.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=".unpacking-", dir=shelf))
    except OSError as error:
        raise ScenarioError(f"cache folder {shelf}: cannot be created: {error.strerror} "
                            "(set COSIM_CACHE_DIR to a writable folder)") from None
    try:
        with zipfile.ZipFile(archive) as zipped:
            zipped.extractall(scratch)
        os.rename(scratch, target)
    except zipfile.BadZipFile:
        raise ScenarioError(f"{archive} is not a zip archive (.{kind})") from None
    except OSError:
        if not target.is_dir():  # not the race with another process that unpacked it first
            raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    _prune(shelf)
    return target


def _prune(shelf: Path) -> None:
    """Remove old, unused entries beyond the newest KEEP_ENTRIES."""
    now = time.time()
    entries = sorted((p for p in shelf.iterdir() if p.is_dir() and not p.name.startswith(".")),
                     key=lambda p: p.stat().st_mtime, reverse=True)
    for entry in entries[KEEP_ENTRIES:]:
        if now - entry.stat().st_mtime > PRUNE_AFTER_S:
            shutil.rmtree(entry, ignore_errors=True)
