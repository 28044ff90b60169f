"""Build the example's controller (PdController.fmu, pythonfmu) into fmus/ beside this file:

    python examples/own_controller/build.py
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def build(out: Path = HERE / "fmus") -> Path:
    """Build PdController.fmu into ``out``; its path."""
    from pythonfmu.builder import FmuBuilder

    out.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(HERE / "PdController.py", dest=out))


if __name__ == "__main__":
    print(build(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "fmus"))
