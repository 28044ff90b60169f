"""``cosim report DIR``: one self-contained HTML page of a results folder, to share a run as one file.

The page holds the figures (drawn into DIR, embedded as PNG data), the animation (DIR/animation.mp4 or .gif,
made if missing unless ``animation`` is off), the tracking metrics, and the scenario and parameters from
metadata.json. It loads nothing from anywhere else.
"""

from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path

from orchestrator.errors import ScenarioError
from orchestrator.interrupts import InterruptFlag
from orchestrator.outputs import writable_file
from orchestrator.results import read_metadata, read_results

from .animation import FrameProgress, animate, clip_options
from .figures import plot_results, run_label
from .metrics import TRACKING_OPTIONS, tracking_metrics

METRIC_LABELS = {
    "tracking_rms_m": ("tracking error, RMS over the run", "m"),
    "tracking_max_settled_m": ("tracking error, max over the settled window", "m"),
    "swing_max_settled_rad_s": ("swing rate, max over the settled window", "rad/s"),
    "tension_min_n": ("smallest tether tension", "N"),
    "slack": ("a tether went slack", ""),
    "solve_time_median_s": ("controller computation, median", "s"),
    "solve_time_max_s": ("controller computation, max", "s"),
}


def write_report(folder: Path, out: Path | None = None, animation: bool = True,
                 interrupt: InterruptFlag | None = None, progress: FrameProgress | None = None) -> Path:
    """Write the page (default DIR/report.html); returns its path (an interrupt stops it, nothing written).

    ``progress(frame, frames)``: told after each frame of an animation this makes."""
    folder = Path(folder)
    d = read_results(folder)
    meta = read_metadata(folder)
    out = writable_file(Path(out) if out is not None else folder / "report.html")
    figures = plot_results(folder)
    clip = _animation(folder, animation, interrupt, progress)
    label = run_label(folder, meta, None)
    parts = [f"<h1>{html.escape(label)}</h1>", _summary(meta, d), _metrics_table(d)]
    if clip is not None:
        parts.append(_clip_element(clip))
    parts += [f'<figure><img alt="{html.escape(p.stem)}" src="data:image/png;base64,{_b64(p)}">'
              f"<figcaption>{html.escape(p.stem.replace('_', ' '))}</figcaption></figure>" for p in figures]
    parts.append(_parameters(meta))
    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(label)}</title><style>{STYLE}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    partial = out.with_suffix(".partial.html")
    try:
        partial.write_text(page)
        partial.replace(out)
    except OSError as error:
        partial.unlink(missing_ok=True)
        raise ScenarioError(f"--out {out}: cannot be written: {error.strerror}") from None
    return out


STYLE = ("body{font-family:sans-serif;max-width:980px;margin:2em auto;color:#222}"
         "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}"
         "figure{margin:1.5em 0}img,video{max-width:100%}figcaption{color:#555;font-size:.9em}"
         "pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:.85em}")


def _b64(path: Path) -> str:
    return base64.b64encode(Path(path).read_bytes()).decode("ascii")


def _animation(folder: Path, make: bool, interrupt: InterruptFlag | None,
               progress: FrameProgress | None) -> Path | None:
    for name in ("animation.mp4", "animation.gif"):
        if (folder / name).exists():
            return folder / name
    if not make:
        return None
    try:
        return animate(folder, None, clip_options(), interrupt, progress)
    except ScenarioError:
        return None  # results without the columns the animation draws (a replay, a feed-forward case part)


def _clip_element(clip: Path) -> str:
    """The clip as a VP9 WebM video (which every browser plays; H.264 is missing from some), or the GIF."""
    if clip.suffix == ".mp4":
        import subprocess

        done = subprocess.run(["ffmpeg", "-v", "error", "-i", str(clip), "-c:v", "libvpx-vp9", "-b:v", "0", "-crf", "40",
                               "-row-mt", "1", "-f", "webm", "pipe:1"], capture_output=True, check=False)
        if done.returncode == 0 and done.stdout:
            video = base64.b64encode(done.stdout).decode("ascii")
            return (f'<figure><video id="animation" controls muted loop src="data:video/webm;base64,{video}"></video>'
                    "<figcaption>animation (animation.mp4 beside the results)</figcaption></figure>")
        return f"<p>animation: {html.escape(clip.name)} beside the results (ffmpeg could not convert it for the page)</p>"
    return f'<figure><img alt="animation" src="data:image/gif;base64,{_b64(clip)}"><figcaption>animation</figcaption></figure>'


def _summary(meta: dict, d: dict) -> str:
    rows = [("status", meta.get("status", "?")), ("simulated", f"{d['time'][0]:g} s to {d['time'][-1]:g} s"),
            ("wall time", f"{meta.get('wall_time', float('nan')):.2f} s"),
            ("real-time factor", f"{meta.get('real_time_factor') or float('nan'):.2f}"),
            ("scenario file", meta.get("scenario") or "(built in code)"), ("error", meta.get("error") or "none")]
    verdict = meta.get("verdict") or {}
    if verdict.get("reasons"):
        rows.append(("degraded because", "; ".join(verdict["reasons"])))
    messages = meta.get("fmu_messages") or []
    if messages:
        rows.append(("FMU messages", f"{sum(m['count'] for m in messages)} at warning level or above: " +
                     "; ".join(f"{m['component']} {m['count']} x {m['message']}" for m in messages[:3])))
    return _table(rows, ("", ""))


def _metrics_table(d: dict) -> str:
    values = tracking_metrics(d, TRACKING_OPTIONS, None)
    rows = []
    for key, (text, unit) in METRIC_LABELS.items():
        value = values.get(key)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        rows.append((text, f"{value:.4g} {unit}".strip() if not isinstance(value, bool) else str(value)))
    return "<h2>Metrics</h2><p>Settled window: the last quarter of the run.</p>" + _table(rows, ("metric", "value"))


def _parameters(meta: dict) -> str:
    record = meta.get("parameters", {})
    parts = ["<h2>Scenario and parameters</h2>"]
    fmus = meta.get("fmus", {})
    if fmus:
        parts.append(_table([(name, info.get("file", "")) for name, info in fmus.items()], ("component", "FMU")))
    shared = record.get("shared", {})
    if shared:
        preset = f" (preset {record['preset']})" if record.get("preset") else ""
        parts.append(f"<h3>Shared parameters{html.escape(preset)}</h3>"
                     + _table([(k, f"{v['value']!r} -> {', '.join(v['bound_to'])}") for k, v in shared.items()],
                              ("name", "value and bindings")))
    overrides = meta.get("parameter_overrides", {})
    if overrides:
        parts.append("<h3>Set for this run</h3>" + _table(list(overrides.items()), ("name", "value")))
    parts.append("<h3>metadata.json</h3><pre>" + html.escape(json.dumps(meta, indent=2, default=str)) + "</pre>")
    return "\n".join(parts)


def _table(rows, header) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header) if any(header) else ""
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table>{'<tr>' + head + '</tr>' if head else ''}{body}</table>"
