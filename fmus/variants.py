"""The FMUs built per robot count, and where the build for n robots goes.

BalloonPlant, Mpc and Profile have variables for every robot (ugv1.* .. ugvN.*), so each build of them is for
one robot count n, a build parameter (``python -m fmus.build --robots N``). The FMU records it: its
modelDescription.xml holds ``<Build robots="n"/>`` under the tool BUILD_TOOL (written by
cosim.fmi.description.write_build_parameters, read back by ``built_robot_count``). The file names do not
change with the count (``Mpc.fmu`` for any n): the FMUs for the paper's three robots sit in the FMU folder, the
ones for another n in its subfolder ``variant_folder(folder, n)``. Nothing reads a count from a name.
Ugv, UgvSerialBridge and Wind do not depend on the count.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree.ElementTree import ParseError, fromstring

from cosim.fmi.description import read_build_parameters
from cosim.parameters import N_UGV, check_robot_count

#: The FMUs whose variables name every robot: built for one robot count.
PER_ROBOT_COUNT: tuple[str, ...] = ("BalloonPlant", "Mpc", "Profile")


def variant_folder(fmu_dir: Path, robots: int = N_UGV) -> Path:
    """Where the FMUs of PER_ROBOT_COUNT built for ``robots`` robots go under the FMU folder ``fmu_dir``:
    ``fmu_dir`` itself for the paper's three, ``fmu_dir/robots-N`` for N robots."""
    check_robot_count(robots)
    return Path(fmu_dir) if robots == N_UGV else Path(fmu_dir) / f"robots-{robots}"


def built_robot_count(fmu: Path) -> int | None:
    """The robot count FMU file ``fmu`` records it was built for; None if it records none (a count-independent
    FMU, another tool's FMU) or cannot be read."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            root = fromstring(archive.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ParseError):
        return None
    return read_build_parameters(root).get("robots")
