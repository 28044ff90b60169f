"""``cosim plot DIR``: the paper's figures from a results folder, as PNG files.

Columns are found by name in results.csv ('component.variable'); titles name the scenario and the
controller (from metadata.json). Each figure is drawn when its columns exist:

- payload_position.png: payload x, y, z against the reference, three stacked panels;
- swing_rates.png: the payload's swing rates about x and y [rad/s];
- ugv_accelerations.png: per robot, the commanded (MPC) and applied accelerations ax, ay [m/s^2] and the
  turning acceleration alpha [rad/s^2], with the limits +-a_max and +-alpha_max drawn;
- tensions.png: every robot tether's tension and the payload string's, on an axis that shows their
  variation, the MPC's minimum tension drawn;
- ugv_paths.png: the robots' paths and the payload's in plan;
- ugv_velocities.png and payload_motion.png: for the feed-forward Cases (no controller), as the paper shows them.
"""

from __future__ import annotations

from pathlib import Path


from orchestrator.errors import ScenarioError
from orchestrator.outputs import writable_folder
from orchestrator.results import read_metadata, read_results

#: Smallest span [m or the quantity's unit] an axis shows, so that round-off (1e-16) is not drawn as motion.
MIN_SPAN = {"m": 2e-3, "rad/s": 2e-4, "m/s": 2e-4, "N": 0.2}
PREVIEW_NOTE = ("The MPC previews the reference over its horizon (15 s), so the payload starts moving "
                "before each step of the reference.")
TENSION_NOTE = ("Tension steps every 1 s: each new MPC command changes the robots' accelerations at once "
                "(the controller's sample time).")
COMMAND_NOTE = ("Commanded: the MPC's output at the time it is computed; the robots apply it one controller sample "
                "(1 s) later, as the MPC plans.")
SWING_NAMES = {"dphi": "swing rate about x, dphi_P/dt", "dtheta": "swing rate about y, dtheta_P/dt"}


def _robots(d: dict) -> list[str]:
    return sorted({n.split(".")[0] for n in d if n.startswith("ugv") and n.endswith(".x") and n.count(".") == 1})


def run_label(folder: Path, meta: dict, title: str | None) -> str:
    """'scenario (controller)' from metadata.json, or ``title``."""
    if title:
        return title
    components = meta.get("parameters", {}).get("components", {})
    if "mpc" in components or "mpc" in meta.get("fmus", {}):
        controller = (components.get("mpc", {}).get("controller.kind")
                      or meta.get("parameter_overrides", {}).get("mpc.controller.kind") or "ltv")
    else:
        controller = "feed-forward" if "profile" in meta.get("fmus", {}) else "no controller"
    return f"{meta.get('scenario_name', Path(folder).name)} ({controller})"


def _limits(meta: dict, robot: str) -> tuple[float, float]:
    """a_max [m/s^2], alpha_max [rad/s^2] of a robot: its parameters in metadata.json, else the defaults."""
    from cosim.parameters import UgvParams

    set_values = meta.get("parameters", {}).get("components", {}).get(robot, {})
    defaults = UgvParams()
    return float(set_values.get("a_max", defaults.a_max)), float(set_values.get("alpha_max", defaults.alpha_max))


def _min_tension(meta: dict) -> float:
    from cosim.mpc.controller import MpcSettings

    return float(meta.get("parameters", {}).get("components", {}).get("mpc", {}).get("mpc.min_tension",
                                                                                   MpcSettings().min_tension))


def _figure(rows: int, title: str, columns: int = 1, height: float = 2.4):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, columns, figsize=(8 if columns == 1 else 11, height * rows + 0.9), sharex=True,
                             squeeze=False)
    fig.suptitle(title)
    return fig, axes


def _keep_span(ax, unit: str) -> None:
    low, high = ax.get_ylim()
    span = MIN_SPAN.get(unit)
    if span is not None and high - low < span:
        middle = (low + high) / 2
        ax.set_ylim(middle - span / 2, middle + span / 2)


def _save(fig, path: Path, note: str = "", time_axis: bool = True) -> Path:
    import matplotlib.pyplot as plt

    for ax in fig.axes:
        ax.grid(True, alpha=0.4)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=7)
    if time_axis:
        for ax in fig.axes[-1:]:
            ax.set_xlabel("time [s]")
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, style="italic", va="bottom")
    fig.tight_layout(rect=(0, 0.03 if note else 0, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_results(folder: Path, out: Path | None = None, title: str | None = None) -> list[Path]:
    """Draw every figure whose columns exist; returns the PNG paths."""
    folder = Path(folder)
    d = read_results(folder)
    meta = read_metadata(folder)
    out = writable_folder(folder if out is None else Path(out))
    label = run_label(folder, meta, title)
    written = [path for draw in (_payload_position, _swing_rates, _accelerations, _tensions, _paths, _velocities,
                                 _payload_motion) for path in [draw(d, meta, label, out)] if path is not None]
    if not written:
        raise ScenarioError(f"{folder}: results.csv has none of the columns the figures need (plant.payload.*, "
                            "*.tension, ugv*.x, ...)")
    return written


def _payload_position(d: dict, meta: dict, label: str, out: Path) -> Path | None:
    if not all(f"plant.payload.{a}" in d for a in "xyz"):
        return None
    reference = all(f"mpc.ref.{a}" in d for a in "xyz")
    if not reference:
        return None  # the feed-forward Cases: payload_motion.png
    fig, axes = _figure(3, f"Payload position - {label}")
    t = d["time"]
    for ax, a in zip(axes[:, 0], "xyz"):
        ax.plot(t, d[f"plant.payload.{a}"], label=f"payload {a}")
        ax.step(t, d[f"mpc.ref.{a}"], where="post", linestyle="--", label=f"reference {a}")
        ax.set_ylabel(f"{a} [m]")
        _keep_span(ax, "m")
    return _save(fig, out / "payload_position.png", PREVIEW_NOTE)


def _swing_rates(d: dict, meta: dict, label: str, out: Path) -> Path | None:
    names = [n for n in ("dphi", "dtheta") if f"plant.payload.{n}" in d]
    if not names:
        return None
    fig, axes = _figure(1, f"Payload swing rates - {label}")
    ax = axes[0, 0]
    for n in names:
        ax.plot(d["time"], d[f"plant.payload.{n}"], label=SWING_NAMES[n])
    ax.set_ylabel("swing rate [rad/s]")
    _keep_span(ax, "rad/s")
    return _save(fig, out / "swing_rates.png")


def _accelerations(d: dict, meta: dict, label: str, out: Path) -> Path | None:
    robots = [r for r in _robots(d) if f"{r}.applied_ax" in d]
    if not robots:
        return None
    fig, axes = _figure(3, f"UGV accelerations: commanded (dashed) and applied - {label}", columns=len(robots),
                        height=2.0)
    t = d["time"]
    for column, robot in enumerate(robots):
        a_max, alpha_max = _limits(meta, robot)
        for row, (field, unit, limit) in enumerate((("ax", "m/s^2", a_max), ("ay", "m/s^2", a_max),
                                                    ("alpha", "rad/s^2", alpha_max))):
            ax = axes[row, column]
            ax.step(t, d[f"{robot}.applied_{field}"], where="post", label="applied")
            if f"mpc.{robot}.{field}" in d:
                ax.step(t, d[f"mpc.{robot}.{field}"], where="post", linestyle="--", label="commanded")
            for sign in (1, -1):
                ax.axhline(sign * limit, color="tab:red", linewidth=0.8, linestyle=":",
                           label=f"limit +-{limit:g}" if sign == 1 else None)
            ax.set_ylim(-1.3 * limit, 1.3 * limit)
            if column == 0:
                ax.set_ylabel(f"{field} [{unit}]")
            if row == 0:
                ax.set_title(robot, fontsize=9)
    for ax in axes[-1, :]:
        ax.set_xlabel("time [s]")
    return _save(fig, out / "ugv_accelerations.png", COMMAND_NOTE if "mpc.ref.x" in d else "", time_axis=False)


def _tensions(d: dict, meta: dict, label: str, out: Path) -> Path | None:
    tethers = sorted(n for n in d if n.startswith("plant.tether") and n.endswith(".tension"))
    if not tethers:
        return None
    fig, axes = _figure(2 if "plant.payload.tension" in d else 1, f"Tether tensions - {label}", height=2.6)
    t = d["time"]
    ax = axes[0, 0]
    for k, name in enumerate(tethers):
        ax.plot(t, d[name], label=f"robot tether {name.split('.')[1][-1]}", linestyle=("-", "--", ":", "-.")[k % 4],
                linewidth=1.2 + 0.4 * (len(tethers) - k) / len(tethers))
    has_controller = "mpc.ref.x" in d
    ax.set_ylabel("tension [N]")
    _keep_span(ax, "N")
    if has_controller:  # the bound, drawn where it is; named in the legend when it lies below the tensions
        minimum = _min_tension(meta)
        low, high = ax.get_ylim()
        if minimum >= low - 0.2 * (high - low):
            ax.axhline(minimum, color="tab:red", linewidth=0.8, linestyle=":", label=f"MPC minimum {minimum:g} N")
            ax.set_ylim(min(low, minimum - 0.05 * (high - low)), high)
        else:
            ax.plot([], [], color="tab:red", linewidth=0.8, linestyle=":",
                    label=f"MPC minimum {minimum:g} N (below this axis)")
    if "plant.payload.tension" in d:
        axes[1, 0].plot(t, d["plant.payload.tension"], color="k", label="payload string")
        axes[1, 0].set_ylabel("tension [N]")
        _keep_span(axes[1, 0], "N")
    return _save(fig, out / "tensions.png", TENSION_NOTE if has_controller else "")


def _paths(d: dict, meta: dict, label: str, out: Path) -> Path | None:
    robots = _robots(d)
    if not robots:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 6))
    fig.suptitle(f"Paths in plan - {label}")
    for robot in robots:
        line, = ax.plot(d[f"{robot}.x"], d[f"{robot}.y"], label=robot)
        ax.plot(d[f"{robot}.x"][0], d[f"{robot}.y"][0], "o", color=line.get_color())
        ax.plot(d[f"{robot}.x"][-1], d[f"{robot}.y"][-1], "s", color=line.get_color())
    if "plant.payload.x" in d:
        ax.plot(d["plant.payload.x"], d["plant.payload.y"], color="k", label="payload")
    if "mpc.ref.x" in d:
        ax.plot(d["mpc.ref.x"], d["mpc.ref.y"], "x", color="tab:green", label="reference")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return _save(fig, out / "ugv_paths.png", "circles: start, squares: end", time_axis=False)


def _velocities(d: dict, meta: dict, label: str, out: Path) -> Path | None:
    robots = [r for r in _robots(d) if f"{r}.vx" in d]
    if not robots or "mpc.ref.x" in d:
        return None  # the paper shows the robots' velocities for the feed-forward Cases
    fig, axes = _figure(2, f"UGV velocities - {label}")
    for ax, field in zip(axes[:, 0], ("vx", "vy")):
        for robot in robots:
            ax.plot(d["time"], d[f"{robot}.{field}"], label=robot)
        ax.set_ylabel(f"{field} [m/s]")
        _keep_span(ax, "m/s")
    return _save(fig, out / "ugv_velocities.png")


def _payload_motion(d: dict, meta: dict, label: str, out: Path) -> Path | None:
    if "mpc.ref.x" in d or not all(f"plant.payload.{a}" in d for a in "xyz"):
        return None
    fig, axes = _figure(3, f"Payload motion - {label}")
    for ax, a in zip(axes[:, 0], "xyz"):
        ax.plot(d["time"], d[f"plant.payload.{a}"], label=f"payload {a}")
        ax.set_ylabel(f"{a} [m]")
        _keep_span(ax, "m")
    return _save(fig, out / "payload_motion.png")
