"""Content-addressed extraction of .ssp and .fmu archives, shared by every run on the machine.

An archive is unpacked once into ``<cache>/<kind>/<sha256 of its bytes>/`` and reused by every later run,
campaign worker and command; nothing is left in the temporary folder. The folder appears atomically
(unpacked into ``.unpacking-<pid>-*`` beside it, then renamed), so concurrent processes see a whole
extraction or none; a scratch folder whose process has gone (an interrupted unpacking) is removed.
Archives are checked first (orchestrator.archives: entry count, unpacked size, no links or devices): a
refused archive leaves nothing behind.

Size bound: after each new entry the cache is pruned, least recently used first, to ``COSIM_CACHE_MAX_BYTES``
(default 2 GiB); an entry used in the last ``IN_USE_S`` seconds is kept (a running process may still read
it), so the bound can be exceeded while that many runs are live. ``cosim cache`` lists, sizes and cleans it.

Cache folder: $COSIM_CACHE_DIR, else $XDG_CACHE_HOME/cosim-orchestrator, else ~/.cache/cosim-orchestrator.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .archives import safe_extract
from .errors import ScenarioError

DEFAULT_MAX_BYTES = 2 << 30
IN_USE_S = 600.0
KINDS = ("ssp", "fmu", "campaign")  # campaign: scenario archives sent to this machine by a campaign
SCRATCH_PREFIX = ".unpacking-"
_CHUNK = 1 << 20


@dataclass(frozen=True)
class CacheEntry:
    """One unpacked archive: its kind ('ssp', 'fmu'), folder, size [bytes] and last use [s since the epoch]."""

    kind: str
    path: Path
    size: int
    last_used: float


def cache_root() -> Path:
    """The cache folder (see the module docstring)."""
    if os.environ.get("COSIM_CACHE_DIR"):
        return Path(os.environ["COSIM_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cosim-orchestrator"


def max_cache_bytes() -> int:
    """The size bound: COSIM_CACHE_MAX_BYTES, else DEFAULT_MAX_BYTES (ScenarioError if not an integer >= 0)."""
    text = os.environ.get("COSIM_CACHE_MAX_BYTES")
    if not text:
        return DEFAULT_MAX_BYTES
    if not text.isdigit():
        raise ScenarioError(f"COSIM_CACHE_MAX_BYTES={text!r}: must be a whole number of bytes (0 keeps nothing unused)")
    return int(text)


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for chunk in iter(lambda: stream.read(_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def extracted(archive: Path, kind: str) -> Path:
    """The folder holding the unpacked ``archive`` (a zip file), unpacking it on first use.

    ``kind`` ('ssp', 'fmu') names the cache's sub-folder. A file that is not a zip archive, or one
    orchestrator.archives refuses, raises ScenarioError naming it; nothing is then cached.
    """
    archive = Path(archive)
    try:
        digest = file_digest(archive)
    except OSError as error:
        raise ScenarioError(f"{archive}: cannot be read: {error.strerror}") from None
    shelf = cache_root() / kind
    target = shelf / digest[:32]
    if target.is_dir():
        _touch(target)
        return target
    try:
        shelf.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=f"{SCRATCH_PREFIX}{os.getpid()}-", dir=shelf))
    except OSError as error:
        raise ScenarioError(f"cache folder {shelf}: cannot be created: {error.strerror} "
                            "(set COSIM_CACHE_DIR to a writable folder)") from None
    try:
        safe_extract(archive, scratch, str(archive))
        os.rename(scratch, target)
    except zipfile.BadZipFile as error:
        raise ScenarioError(f"{archive} is not a valid zip archive (.{kind}): {error}") from None
    except OSError:
        if not target.is_dir():  # not the race with another process that unpacked it first
            raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    prune(max_cache_bytes(), keep=target)
    return target


def _touch(path: Path) -> None:
    try:
        os.utime(path)  # marks it used, for pruning
    except OSError:
        pass  # a read-only cache is still usable


def entries() -> list[CacheEntry]:
    """Every unpacked archive in the cache, least recently used first."""
    found = []
    for kind in KINDS:
        shelf = cache_root() / kind
        if not shelf.is_dir():
            continue
        for path in shelf.iterdir():
            if path.is_dir() and not path.name.startswith("."):
                found.append(CacheEntry(kind, path, _folder_size(path), path.stat().st_mtime))
    return sorted(found, key=lambda e: e.last_used)


def _folder_size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file() and not p.is_symlink())


def prune(max_bytes: int, keep: Path | None = None, now: float | None = None) -> list[CacheEntry]:
    """Remove least recently used entries until the cache holds at most ``max_bytes``, sparing ``keep`` and
    every entry used in the last IN_USE_S seconds, and every interrupted unpacking; the entries removed."""
    now = time.time() if now is None else now
    remove_interrupted_unpacking()
    listed = entries()
    total = sum(e.size for e in listed)
    removed = []
    for entry in listed:
        if total <= max_bytes:
            break
        if entry.path == keep or now - entry.last_used < IN_USE_S:
            continue
        shutil.rmtree(entry.path, ignore_errors=True)
        total -= entry.size
        removed.append(entry)
    return removed


def clean() -> list[CacheEntry]:
    """Remove every entry (and interrupted unpacking); the entries removed. For when no run is using the cache."""
    listed = entries()
    for entry in listed:
        shutil.rmtree(entry.path, ignore_errors=True)
    remove_interrupted_unpacking(everything=True)
    return listed


def remove_interrupted_unpacking(everything: bool = False) -> int:
    """Remove the scratch folders of unpackings whose process is gone (``everything``: all); how many."""
    count = 0
    for kind in KINDS:
        shelf = cache_root() / kind
        if not shelf.is_dir():
            continue
        for path in shelf.glob(f"{SCRATCH_PREFIX}*"):
            if everything or not _process_alive(path.name[len(SCRATCH_PREFIX):].split("-", 1)[0]):
                shutil.rmtree(path, ignore_errors=True)
                count += 1
    return count


def _process_alive(pid_text: str) -> bool:
    if not pid_text.isdigit():
        return False
    try:
        os.kill(int(pid_text), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True
