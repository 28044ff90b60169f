"""The cache does not grow with rebuilds: `cosim build` N times from unchanged sources, each followed by a
short run of the paper's scenario, into a fresh cache folder; the cache's size after each.

    python bench/cache_growth.py [--rebuilds 10]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from common import REPO  # noqa: E402


def cache_size(folder: Path) -> tuple[int, int]:
    """(entries, bytes) of the cache's unpacked archives."""
    entries = [p for kind in ("ssp", "fmu", "campaign") for p in (folder / kind).glob("*")
               if p.is_dir() and not p.name.startswith(".")] if folder.exists() else []
    return len(entries), sum(f.stat().st_size for e in entries for f in e.rglob("*") if f.is_file())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rebuilds", type=int, default=10)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="cosim-cache-bench-") as scratch:
        cache, build = Path(scratch) / "cache", Path(scratch) / "build"
        env = {**os.environ, "COSIM_CACHE_DIR": str(cache)}
        print("| rebuild | cache entries | cache size [MB] |\n|---|---|---|")
        for k in range(1, args.rebuilds + 1):
            for command in (["build", "--out", str(build)],
                            ["run", str(build / "scenarios" / "paper_closed_loop.ssp"), "--out", str(Path(scratch) / "run"),
                             "--stop-time", "1", "--overwrite", "--quiet"]):
                subprocess.run([sys.executable, "-m", "balloon_app", *command], check=True, cwd=REPO, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            entries, size = cache_size(cache)
            print(f"| {k} | {entries} | {size / 1e6:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
