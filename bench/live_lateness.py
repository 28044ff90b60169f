"""The live view does not slow the paced loop: lateness of the paper's scenario in real time, without the
live view, with it served, and with the page open in headless chromium (polling five times a second).

    python bench/live_lateness.py [--stop-time 20]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import REPO, ensure_built  # noqa: E402


def run(out: Path, live: bool, browser: bool, stop: float) -> dict:
    command = [sys.executable, "-m", "balloon_app", "run", "paper_closed_loop", "--out", str(out), "--overwrite",
               "--stop-time", str(stop), "--real-time", "1", "--quiet", "--live" if live else "--no-live"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO)
    driver = None
    if live:
        url = None
        while url is None:
            found = re.search(r"live view: (\S+)", process.stderr.readline())
            url = found.group(1) if found else None
        if browser:
            from selenium import webdriver
            from selenium.webdriver.chrome.options import Options
            from selenium.webdriver.chrome.service import Service

            options = Options()
            for flag in ("--headless=new", "--no-sandbox", "--disable-gpu"):
                options.add_argument(flag)
            options.binary_location = "/usr/bin/chromium"
            driver = webdriver.Chrome(options=options, service=Service("/usr/bin/chromedriver"))
            driver.get(url)
    process.wait()
    if driver is not None:
        driver.quit()
    return json.loads((out / "metadata.json").read_text())["real_time"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=20.0)
    args = parser.parse_args()
    ensure_built()
    print(f"paper_closed_loop, {args.stop_time:g} s paced at real time, 20 Hz base step:\n")
    print("| live view | lateness median [ms] | p99 [ms] | max [ms] | missed deadlines |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="cosim-live-bench-") as scratch:
        for label, live, browser in (("none", False, False), ("served, no page open", True, False),
                                     ("page open in headless chromium", True, True)):
            r = run(Path(scratch) / label.split()[0], live, browser, args.stop_time)
            print(f"| {label} | {1e3 * r['lateness_median_s']:.3f} | {1e3 * r['lateness_p99_s']:.3f} | "
                  f"{1e3 * r['lateness_max_s']:.2f} | {r['missed_deadlines']} of {r['steps']} |")
            time.sleep(0.5)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
