"""Build the FMUs with pythonfmu: ``python fmus/build.py [--out build/fmus] [NAME ...]``.

Each FMU carries the ``cosim`` package (src/cosim) in its resources and a
requirements.txt naming the Python packages it needs, so it runs on any
machine with Python and those packages, without this repository.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
LIBRARY = REPO / "src" / "cosim"
FMU_NAMES = ("BalloonPlant", "Ugv", "Mpc", "UgvSerialBridge", "Wind", "Profile")
#: Python packages every FMU imports (installed by `pythonfmu deploy` from resources/requirements.txt).
REQUIREMENTS = ("numpy>=1.26", "scipy>=1.11", "casadi>=3.6", "osqp>=1.0", "daqp>=0.7", "threadpoolctl>=3.1", "cobs>=1.2", "pyserial>=3.5")
DEFAULT_OUT = REPO / "build" / "fmus"


def build(names: tuple[str, ...] = FMU_NAMES, out: Path = DEFAULT_OUT) -> list[Path]:
    """Build the named FMUs into ``out``; returns their paths."""
    from pythonfmu.builder import FmuBuilder

    unknown = [n for n in names if n not in FMU_NAMES]
    if unknown:
        raise SystemExit(f"unknown FMU {unknown[0]!r}: choose from {', '.join(FMU_NAMES)}")
    sys.path.insert(0, str(LIBRARY.parent))  # the slave scripts import cosim while the XML is generated
    out.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="cosim-build-") as scratch:
        requirements = Path(scratch) / "requirements.txt"
        requirements.write_text("\n".join(REQUIREMENTS) + "\n")
        for name in names:
            built.append(
                FmuBuilder.build_FMU(
                    HERE / f"{name}.py",
                    dest=out,
                    project_files=[LIBRARY, requirements],
                    canGetAndSetFMUstate=True,
                    canSerializeFMUstate=True,
                )
            )
    return [Path(p) for p in built]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=list(FMU_NAMES), help="FMUs to build (default: all)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    args = parser.parse_args(argv)
    for path in build(tuple(args.names), args.out):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
