"""docs/api.md's examples run as written (with the FMU folder pointed at this session's build)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "api.md"


def test_the_api_examples_run_and_show_the_wind_pushing_the_payload(built_fmus, tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    assert len(blocks) == 2
    code = "\n".join(blocks).replace('Path("build/fmus")', repr(str(built_fmus["BalloonPlant"].parent)) .join(("Path(", ")")))
    code = code.replace('Path("out/api_example")', f"Path({str(tmp_path / 'out')!r})")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    downwind = float(re.search(r"payload is (-?[0-9.]+) cm downwind", done.stdout).group(1))
    assert 0.5 < downwind < 100.0  # a 0.5 m/s wind along +x pushes the payload along +x
    header = (tmp_path / "out" / "results.csv").read_text().splitlines()[0]
    assert header == "time,plant.payload.x,plant.tether1.tension"
    peak = float(re.search(r"peak tension of tether 1: ([0-9.]+) N", done.stdout).group(1))
    assert peak > 0.0
