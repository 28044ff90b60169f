"""The live view does not slow the paced loop: lateness of the paper's scenario in real time, without the
live view, with it served, with the page open in headless chromium (polling five times a second), and with
20 clients each polling /state at 20 Hz (their request latency: median, p99, timeouts of 1 s).

    python bench/live_lateness.py [--stop-time 20] [--clients 20]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np

from common import REPO, ensure_built  # noqa: E402


class Pollers:
    """``count`` threads, each GETting /state every 1/``rate`` s until stopped; their latencies and timeouts."""

    def __init__(self, url: str, count: int, rate: float):
        address, _, token = url.partition("?token=")
        self.request = urllib.request.Request(address + "state", headers={"X-Live-Token": token})
        self.period, self.latencies, self.timeouts = 1.0 / rate, [], 0
        self.stopped = threading.Event()
        self.threads = [threading.Thread(target=self.poll, daemon=True) for _ in range(count)]
        for thread in self.threads:
            thread.start()

    def poll(self) -> None:
        while not self.stopped.is_set():
            began = time.monotonic()
            try:
                urllib.request.urlopen(self.request, timeout=1.0).read()
                self.latencies.append(time.monotonic() - began)
            except OSError as error:  # a timeout; a refused or reset connection is the run's end
                if isinstance(getattr(error, "reason", error), ConnectionError):
                    return
                self.timeouts += 1
            self.stopped.wait(max(0.0, self.period - (time.monotonic() - began)))

    def stop(self) -> str:
        self.stopped.set()
        for thread in self.threads:
            thread.join()
        ms = 1e3 * np.array(self.latencies)
        return (f"{len(ms)} requests, median {np.median(ms):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms, "
                f"{self.timeouts} timeouts")


def run(out: Path, live: bool, browser: bool, stop: float, clients: int = 0) -> tuple[dict, str]:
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
    pollers = Pollers(url, clients, 20.0) if clients else None
    process.wait()
    if driver is not None:
        driver.quit()
    polled = pollers.stop() if pollers is not None else "-"
    return json.loads((out / "metadata.json").read_text())["real_time"], polled


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=20.0)
    parser.add_argument("--clients", type=int, default=20)
    args = parser.parse_args()
    ensure_built()
    print(f"paper_closed_loop, {args.stop_time:g} s paced at real time, 20 Hz base step:\n")
    print("| live view | lateness median [ms] | p99 [ms] | max [ms] | missed deadlines | polling clients' requests |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="cosim-live-bench-") as scratch:
        for label, live, browser, clients in (
                ("none", False, False, 0), ("served, no page open", True, False, 0),
                ("page open in headless chromium", True, True, 0),
                (f"{args.clients} clients polling /state at 20 Hz", True, False, args.clients)):
            r, polled = run(Path(scratch) / label.split()[0], live, browser, args.stop_time, clients)
            print(f"| {label} | {1e3 * r['lateness_median_s']:.3f} | {1e3 * r['lateness_p99_s']:.3f} | "
                  f"{1e3 * r['lateness_max_s']:.2f} | {r['missed_deadlines']} of {r['steps']} | {polled} |")
            time.sleep(0.5)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
