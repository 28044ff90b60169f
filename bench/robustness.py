"""The robustness envelope: the paper's task over long runs with the plant differing from the MPC's model.

Each case changes the plant only (``plant.*``, the robots' drive and slip, the wind the MPC is or is not
told of); the MPC keeps the nominal model. Every case runs with ltv and nmpc for --stop-time seconds
(default 300) and is judged by the application's verdict (balloon_app.verdict, the scenario's [task]:
within 3 cm of the reference after 30 s, every tether taut, the controller ok for 90 % of its samples).
Printed: a markdown table, one row per case, and the count of cases tracked / degraded / failed.

    python bench/robustness.py                    # every case, both controllers, 300 s (about 20 min on 2 cores)
    python bench/robustness.py --cases tether-3% nominal --stop-time 60
    python bench/robustness.py --write            # also put the table into docs/results.md (its marked section)
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from common import REPO, ensure_built  # noqa: E402

ROBOTS = (1, 2, 3)
ELEVATION = math.radians(30.0)  # the model's tether.attach_elevation [rad]
SINGLES: dict[str, dict] = {
    "nominal": {},
    "tether -3%": {"plant.tether.length": 3.88},
    "tether +3%": {"plant.tether.length": 4.12},
    "string -3%": {"plant.payload.tether_length": 0.97},
    "string +3%": {"plant.payload.tether_length": 1.03},
    "diameter -3%": {"plant.balloon.diameter": 2.2 * 0.97},
    "diameter +3%": {"plant.balloon.diameter": 2.2 * 1.03},
    "elevation -3 deg": {"plant.tether.attach_elevation": ELEVATION - math.radians(3.0)},
    "elevation +3 deg": {"plant.tether.attach_elevation": ELEVATION + math.radians(3.0)},
    "payload -30%": {"plant.payload.mass": 0.7},
    "payload +30%": {"plant.payload.mass": 1.3},
    "structure -15%": {"plant.balloon.mass": 3.6 * 0.85},
    "structure +15%": {"plant.balloon.mass": 3.6 * 1.15},
    "drag x0.5": {"plant.balloon.drag_coefficient": 0.47 * 0.5},
    "drag x3": {"plant.balloon.drag_coefficient": 0.47 * 3.0},
    "wind 0.3 m/s unmeasured": {"plant.wind.vx": 0.3},
    "wind 0.3 m/s measured": {"plant.wind.vx": 0.3, "mpc.wind.vx": 0.3},
    "wheels, slip 0%": {**{f"ugv{i}.drive": "wheels" for i in ROBOTS}, **{f"ugv{i}.slip": 0.0 for i in ROBOTS}},
    "wheels, slip 5%": {**{f"ugv{i}.drive": "wheels" for i in ROBOTS}, **{f"ugv{i}.slip": 0.05 for i in ROBOTS}},
}
PAIRS = [("tether -3%", "payload +30%"), ("tether +3%", "string -3%"), ("diameter -3%", "payload +30%"),
         ("diameter +3%", "structure -15%"), ("elevation +3 deg", "tether -3%"), ("drag x3", "wind 0.3 m/s unmeasured"),
         ("wheels, slip 5%", "payload +30%"), ("wheels, slip 5%", "wind 0.3 m/s unmeasured"),
         ("structure -15%", "drag x0.5"), ("string +3%", "diameter -3%")]
CONTROLLERS = ("ltv", "nmpc")
RESULTS = REPO / "docs" / "results.md"
START, END = "<!-- robustness: written by python bench/robustness.py --write -->", "<!-- robustness end -->"


def cases() -> dict[str, dict]:
    """Every case by label: the single mismatches, then the pairs."""
    found = dict(SINGLES)
    for a, b in PAIRS:
        found[f"{a} & {b}"] = {**SINGLES[a], **SINGLES[b]}
    return found


def run_case(label: str, controller: str, overrides: dict, stop_time: float) -> dict:
    """One judged run: how it ended, the verdict's reasons and figures after the settling."""
    from balloon_app.library import model_library
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, load_scenario, run_scenario

    source = REPO / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
    library = model_library()
    with tempfile.TemporaryDirectory(prefix="cosim-robust-") as scratch:
        out = Path(scratch) / "run"
        options = RunOptions(out=out, overrides={**overrides, "mpc.controller.kind": controller}, stop_time=stop_time,
                             library=library)
        result = run_scenario(load_scenario(source, library), options, source)
        row = {"label": label, "controller": controller, "status": result.status, "stopped_at": result.stopped_at,
               "reason": result.verdict.reason if result.verdict.degraded else (result.error or "")}
        if (out / "results.csv").exists():
            row.update(figures(read_results(out)))
    return row


def figures(d: dict) -> dict:
    """Largest payload error and lowest tether tension after 30 s, the largest balloon yaw after 60 s."""
    t = d["time"]
    settled, late = t >= 30.0, t >= 60.0
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    tension = np.min([d[f"plant.tether{i}.tension"] for i in ROBOTS], axis=0)
    return {"max_error": float(error[settled].max()) if settled.any() else math.nan,
            "min_tension": float(tension[settled].min()) if settled.any() else math.nan,
            "max_yaw_deg": float(np.degrees(np.abs(d["plant.balloon.psi"][late])).max()) if late.any() else math.nan}


def cell(row: dict) -> str:
    """A table cell: tracks (error, tension) or the verdict and why."""
    numbers = (f"{1e3 * row['max_error']:.1f} mm, T >= {row['min_tension']:.1f} N"
               if not math.isnan(row.get("max_error", math.nan)) else "")
    if row["status"] == "completed":
        return f"tracks: {numbers}"
    if row["status"] == "degraded":
        return f"**degraded** ({numbers}): {shorten(row['reason'])}"
    return f"**failed** at {row['stopped_at']:g} s: {shorten(row['reason'])}"


def shorten(text: str, limit: int = 160) -> str:
    text = re.sub(r"\s+", " ", text).replace("|", "/")
    return text if len(text) <= limit else text[:limit - 3] + "..."


def table(rows: list[dict], stop_time: float) -> list[str]:
    """The markdown table and the summary line."""
    by = {(r["label"], r["controller"]): r for r in rows}
    labels = list(dict.fromkeys(r["label"] for r in rows))
    lines = [f"| plant differs from the model by | {' | '.join(CONTROLLERS)} |", "|---|" + "---|" * len(CONTROLLERS)]
    for label in labels:
        lines.append(f"| {label} | " + " | ".join(cell(by[(label, c)]) for c in CONTROLLERS if (label, c) in by) + " |")
    counts = {s: sum(r["status"] == s for r in rows) for s in ("completed", "degraded", "failed")}
    lines += ["", f"{len(rows)} runs of {stop_time:g} s: {counts['completed']} tracked, {counts['degraded']} degraded, "
              f"{counts['failed']} failed (`python bench/robustness.py`)"]
    return lines


def write_section(lines: list[str]) -> Path:
    """Put ``lines`` between the robustness markers of docs/results.md (appended if there are none)."""
    path = RESULTS
    text = path.read_text()
    section = "\n".join([START, *lines, END])
    if START in text and END in text:
        text = text[:text.index(START)] + section + text[text.index(END) + len(END):]
    else:
        text = text.rstrip("\n") + "\n\n## The robustness envelope\n\n" + section + "\n"
    path.write_text(text)
    return path


def written_section() -> list[str]:
    """The section as docs/results.md holds it now, markers included (bench/report.py keeps it; [] if none)."""
    text = RESULTS.read_text() if RESULTS.exists() else ""
    if START not in text or END not in text:
        return []
    return ["## The robustness envelope", "", *text[text.index(START):text.index(END) + len(END)].splitlines(), ""]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", help="labels of the cases to run (default: all)")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS)
    parser.add_argument("--stop-time", type=float, default=300.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--write", action="store_true", help="write the table into docs/results.md")
    args = parser.parse_args()
    ensure_built()
    chosen = cases()
    unknown = [c for c in args.cases or [] if c not in chosen]
    if unknown:
        raise SystemExit(f"unknown case {unknown[0]!r}; known: {', '.join(chosen)}")
    jobs = [(label, c, chosen[label], args.stop_time) for label in (args.cases or chosen) for c in args.controllers]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run_case, *zip(*jobs)))
    lines = table(rows, args.stop_time)
    print("\n".join(lines))
    if args.write:
        print(write_section(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
