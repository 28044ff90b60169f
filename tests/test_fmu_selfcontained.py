"""An FMU runs without this repository: each is compiled C with its sources, carrying no Python."""

from __future__ import annotations

import zipfile

from .support import NATIVE_FMUS

NATIVE = NATIVE_FMUS  # they refuse at fmi2ExitInitializationMode with fmi2Error


def test_native_fmus_hold_a_binary_without_python_and_their_sources(built_fmus):
    for name in NATIVE:
        with zipfile.ZipFile(built_fmus[name]) as archive:
            names = set(archive.namelist())
            binary = archive.read(f"binaries/linux64/{name}.so")
        assert {"sources/buildDescription.xml", "sources/fmi2_cs.c", "sources/fmi2Functions.h"} <= names
        assert not any(n.startswith("resources/cosim") for n in names)
        assert b"Py_" not in binary and b"libpython" not in binary
