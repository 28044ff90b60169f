"""``cosim plot DIR``: the paper's figures from a results folder, as PNG files.

Columns are found by name in results.csv ('component.variable'), so any
results of a scenario with a payload plant and a controller can be plotted:

- payload_position.png: payload x, y, z against the reference (ref.x/y/z)
- swing_rates.png: payload swing rates dphi, dtheta
- ugv_accelerations.png: each UGV's applied accelerations ax, ay
- tensions.png: robot tether and payload tether tensions
"""

from __future__ import annotations

from pathlib import Path

from orchestrator.errors import ScenarioError
from orchestrator.outputs import writable_folder
from orchestrator.results import read_results


def _find(columns: dict, suffix: str) -> list[str]:
    return sorted(name for name in columns if name.endswith(suffix))


def _figure(rows: int, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.6 * rows + 0.6), sharex=True, squeeze=False)
    fig.suptitle(title)
    return fig, axes[:, 0]


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    for ax in fig.axes:
        ax.grid(True, alpha=0.4)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
    fig.axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_results(folder: Path, out: Path | None = None, title: str | None = None) -> list[Path]:
    """Draw every figure whose columns exist; returns the PNG paths."""
    folder = Path(folder)
    data = read_results(folder)
    out = writable_folder(folder if out is None else Path(out))
    t = data["time"]
    label = title or folder.name
    written = []

    position = {axis: _find(data, f".payload.{axis}") for axis in "xyz"}
    if all(position.values()):
        fig, axes = _figure(3, f"Payload position - {label}")
        for ax, axis in zip(axes, "xyz"):
            ax.plot(t, data[position[axis][0]], label=f"payload {axis}")
            reference = _find(data, f".ref.{axis}")
            if reference:
                ax.step(t, data[reference[0]], where="post", linestyle="--", label=f"reference {axis}")
            ax.set_ylabel(f"{axis} [m]")
        written.append(_save(fig, out / "payload_position.png"))

    rates = _find(data, ".payload.dphi") + _find(data, ".payload.dtheta")
    if rates:
        fig, axes = _figure(1, f"Payload swing rates - {label}")
        for name in rates:
            axes[0].plot(t, data[name], label=name.split(".")[-1])
        axes[0].set_ylabel("swing rate [rad/s]")
        written.append(_save(fig, out / "swing_rates.png"))

    accelerations = _find(data, ".applied_ax") + _find(data, ".applied_ay")
    if accelerations:
        fig, axes = _figure(2, f"UGV accelerations - {label}")
        for ax, axis in zip(axes, ("ax", "ay")):
            for name in _find(data, f".applied_{axis}"):
                ax.step(t, data[name], where="post", label=name.split(".")[0])
            ax.set_ylabel(f"{axis} [m/s^2]")
        written.append(_save(fig, out / "ugv_accelerations.png"))

    tensions = [n for n in data if n.endswith(".tension")]
    if tensions:
        fig, axes = _figure(1, f"Tether tensions - {label}")
        for name in sorted(tensions):
            axes[0].plot(t, data[name], label=".".join(name.split(".")[1:-1]))
        axes[0].axhline(0.0, color="k", linewidth=0.8)
        axes[0].set_ylabel("tension [N]")
        written.append(_save(fig, out / "tensions.png"))
    if not written:
        raise ScenarioError(f"{folder}: results.csv has none of the columns the figures need (payload.*, *.tension, ...)")
    return written
