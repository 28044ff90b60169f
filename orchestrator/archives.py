"""Zip archives (.fmu, .ssp): written reproducibly, read within limits.

Writing (``write_reproducible_zip``): entries sorted by name, every timestamp ``FIXED_DATE`` (the zip
format's earliest), permissions 0644 for files, deflate at level 9. The same inputs give the same bytes,
so a rebuild from unchanged sources adds nothing to the content-addressed cache.

Reading (``safe_extract``): before anything is written the entry count and the sum of the declared sizes
are checked against ``ArchiveLimits``; while copying, the bytes actually inflated are counted (a header may
lie). Absolute names, ``..``, links, devices and other special entries are refused. Limits, overridable by
environment variable:

    COSIM_ARCHIVE_MAX_BYTES    total unpacked bytes of one archive (default 4 GiB)
    COSIM_ARCHIVE_MAX_ENTRIES  entries in one archive (default 20000)
"""

from __future__ import annotations

import os
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from .errors import ScenarioError

FIXED_DATE = (1980, 1, 1, 0, 0, 0)
DEFAULT_MAX_BYTES = 4 << 30
DEFAULT_MAX_ENTRIES = 20_000
_CHUNK = 1 << 20
_FILE_MODE = (stat.S_IFREG | 0o644) << 16


@dataclass(frozen=True)
class ArchiveLimits:
    """What one archive may unpack to: ``max_bytes`` in total, ``max_entries`` entries."""

    max_bytes: int = DEFAULT_MAX_BYTES
    max_entries: int = DEFAULT_MAX_ENTRIES

    @classmethod
    def from_environment(cls) -> "ArchiveLimits":
        """The defaults, or COSIM_ARCHIVE_MAX_BYTES / COSIM_ARCHIVE_MAX_ENTRIES (ScenarioError if not a
        positive integer)."""
        return cls(_positive_environment("COSIM_ARCHIVE_MAX_BYTES", DEFAULT_MAX_BYTES),
                   _positive_environment("COSIM_ARCHIVE_MAX_ENTRIES", DEFAULT_MAX_ENTRIES))


def _positive_environment(name: str, default: int) -> int:
    text = os.environ.get(name)
    if not text:
        return default
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ScenarioError(f"{name}={text!r}: must be a positive integer")
    return value


def write_reproducible_zip(target: Path, entries: dict[str, Path | bytes]) -> Path:
    """Write ``target`` from ``entries`` (name in the archive -> a file to copy, or bytes) reproducibly
    (module docstring); written beside the target and renamed, so a reader never sees half an archive."""
    target = Path(target)
    partial = target.with_name(target.name + ".partial")
    with zipfile.ZipFile(partial, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = _FILE_MODE
            info.create_system = 3  # Unix, whatever the building machine
            content = entries[name]
            data = content if isinstance(content, bytes) else Path(content).read_bytes()
            archive.writestr(info, data, compresslevel=9)
    os.replace(partial, target)
    return target


def folder_entries(root: Path) -> dict[str, Path]:
    """Every file under ``root``, by its path relative to it (POSIX separators), for write_reproducible_zip."""
    root = Path(root)
    return {path.relative_to(root).as_posix(): path for path in root.rglob("*") if path.is_file()}


def normalize_zip(path: Path) -> Path:
    """Rewrite an archive another tool wrote (pythonfmu) reproducibly, in place; its entries keep their bytes."""
    with zipfile.ZipFile(path) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist() if not info.is_dir()}
    return write_reproducible_zip(path, entries)


def check_archive(archive: zipfile.ZipFile, label: str, limits: ArchiveLimits) -> None:
    """ScenarioError naming ``label`` if the archive exceeds ``limits`` or holds an entry that is not a plain
    file or folder under its root; nothing is read but the central directory."""
    members = archive.infolist()
    if len(members) > limits.max_entries:
        raise ScenarioError(f"{label}: {len(members)} entries, more than the {limits.max_entries} allowed "
                            "(COSIM_ARCHIVE_MAX_ENTRIES)")
    declared = sum(m.file_size for m in members)
    if declared > limits.max_bytes:
        raise ScenarioError(f"{label}: unpacks to {declared} bytes, more than the {limits.max_bytes} allowed "
                            "(COSIM_ARCHIVE_MAX_BYTES); refused as a possible zip bomb")
    for member in members:
        _check_member(member, label)


def _check_member(member: zipfile.ZipInfo, label: str) -> None:
    name = PurePosixPath(member.filename.replace("\\", "/"))
    if name.is_absolute() or ".." in name.parts or (name.parts and name.parts[0].endswith(":")):
        raise ScenarioError(f"{label}: entry {member.filename!r} points outside the archive; refused")
    mode = member.external_attr >> 16
    kind = stat.S_IFMT(mode)
    if member.create_system == 3 and kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        what = "a symbolic link" if kind == stat.S_IFLNK else "a device or special file"
        raise ScenarioError(f"{label}: entry {member.filename!r} is {what}; only files and folders are allowed")


def safe_extract(path: Path, destination: Path, label: str, limits: ArchiveLimits | None = None) -> None:
    """Unpack the zip at ``path`` into ``destination`` after check_archive, counting inflated bytes against
    ``limits`` (ScenarioError if exceeded; what was unpacked stays for the caller to remove)."""
    limits = limits or ArchiveLimits.from_environment()
    destination = Path(destination)
    with zipfile.ZipFile(path) as archive:
        check_archive(archive, label, limits)
        written = 0
        for member in archive.infolist():
            target = destination.joinpath(*PurePosixPath(member.filename.replace("\\", "/")).parts)
            if member.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with archive.open(member) as source, open(target, "wb") as sink:
                for chunk in iter(lambda: source.read(_CHUNK), b""):
                    written += len(chunk)
                    if written > limits.max_bytes:
                        raise ScenarioError(f"{label}: inflates past the {limits.max_bytes} bytes allowed "
                                            "(COSIM_ARCHIVE_MAX_BYTES); refused as a possible zip bomb")
                    sink.write(chunk)
