"""Build the example's FMUs (Mass.fmu, Spring.fmu, pythonfmu) into fmus/ beside this file:

    python examples/spring_chain/build.py
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def build(out: Path = HERE / "fmus") -> list[Path]:
    """Build every FMU of the example into ``out``; their paths."""
    from pythonfmu.builder import FmuBuilder

    out.mkdir(parents=True, exist_ok=True)
    return [Path(FmuBuilder.build_FMU(HERE / f"{name}.py", dest=out)) for name in ("Mass", "Spring")]


if __name__ == "__main__":
    for path in build(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "fmus"):
        print(path)
