"""Versions of installed distributions, for a run's metadata.json.

Read from each distribution's ``<name>-<version>.dist-info/METADATA`` (its ``Version:`` field, core metadata)
on ``sys.path``, first match first, as importlib.metadata finds them, without importing importlib.metadata:
that brings the email package, about a tenth of a short ``cosim run``'s wall time. A distribution installed
another way (an .egg-info) is asked of importlib.metadata.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

NOT_INSTALLED = "not installed"


def installed_version(name: str) -> str:
    """The version of distribution ``name`` (any spelling: 'my-package', 'My_Package'), or NOT_INSTALLED."""
    wanted = normalized_name(name)
    for entry in sys.path:
        folder = Path(entry or ".")
        try:
            items = os.listdir(folder)
        except OSError:
            continue
        for item in items:
            stem, dot_info = os.path.splitext(item)
            if dot_info == ".dist-info" and normalized_name(stem.rpartition("-")[0]) == wanted:
                version = metadata_version(folder / item / "METADATA")
                if version:
                    return version
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return NOT_INSTALLED


def normalized_name(name: str) -> str:
    """A distribution name as PEP 503 compares them: runs of '-', '_', '.' are one '-', lower case."""
    return re.sub(r"[-_.]+", "-", name).lower()


def metadata_version(path: Path) -> str | None:
    """The ``Version:`` field of a METADATA file's header (None if it has none or cannot be read)."""
    try:
        with open(path, encoding="utf-8") as text:
            for line in text:
                if not line.strip():
                    break  # the header ends at the first empty line; the description follows
                key, colon, value = line.partition(":")
                if colon and key.strip().lower() == "version":
                    return value.strip()
    except (OSError, UnicodeDecodeError):
        return None
    return None
