"""``cosim animate DIR``: a 3D animation of a results folder, as MP4 (ffmpeg) or GIF (pillow).

Drawn from results.csv and metadata.json only: the balloon as a wireframe sphere at its attitude, each tether
from its robot to its anchor coloured by its tension (slack: dashed grey), each robot as a box at its pose
with its heading, the payload and its string, the reference waypoints and the payload's trail, the ground,
the clock and the current tracking error. The geometry (balloon diameter, anchor elevation and azimuth
offset) is the plant's: its parameters in metadata.json, else the model library's defaults.

Frame k shows the results at t_0 + k * speed / fps: real time at speed 1.
"""

from __future__ import annotations

import math
import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.errors import OrchestratorError, ScenarioError
from orchestrator.interrupts import Interrupted, InterruptFlag
from orchestrator.outputs import writable_file
from orchestrator.results import read_metadata, read_results

from .figures import run_label
from cosim.robot_layout import robot_name

ROBOT_SIZE = 0.4  # [m]: side of the drawn robot box


@dataclass(frozen=True)
class AnimationOptions:
    """How the clip is made: frames per second, speed factor (1: real time), GIF instead of MP4, size."""

    fps: float = 10.0
    speed: float = 1.0
    gif: bool = False
    width_px: int = 800
    height_px: int = 600

    def check(self) -> None:
        """ScenarioError naming every bad option."""
        problems = [f"--{name} {value!r}: must be a finite number > 0"
                    for name, value in (("fps", self.fps), ("speed", self.speed)) if not (math.isfinite(value) and value > 0)]
        if problems:
            raise ScenarioError("\n".join(problems))


@dataclass(frozen=True)
class Scene:
    """What the animation draws, as arrays over the results' rows."""

    time: np.ndarray
    balloon: np.ndarray  # (K, 6): x, y, z [m], phi, theta, psi [rad]
    payload: np.ndarray  # (K, 3)
    reference: np.ndarray | None  # (K, 3)
    robots: np.ndarray  # (K, n, 3): x, y [m], theta [rad]
    tensions: np.ndarray  # (K, n) [N]
    anchors: np.ndarray  # (K, n, 3): tether anchors on the balloon [m]
    payload_anchor: np.ndarray  # (K, 3)
    radius: float  # [m]
    title: str


def load_scene(folder: Path) -> Scene:
    """The scene of a results folder (ScenarioError if a needed column is missing)."""
    d = read_results(folder)
    balloon_columns = [f"plant.balloon.{a}" for a in ("x", "y", "z", "phi", "theta", "psi")]
    payload_columns = [f"plant.payload.{a}" for a in "xyz"]
    robots = sorted({name.split(".")[0] for name in d if name.startswith("ugv") and name.endswith(".theta")})
    needed = balloon_columns + payload_columns + [f"{r}.{a}" for r in robots for a in ("x", "y", "theta")]
    missing = [c for c in needed if c not in d]
    if missing or not robots:
        raise ScenarioError(f"{folder}: results.csv lacks what the animation draws: {', '.join(missing) or 'ugv*.theta'} "
                            "(record every output, the default of `cosim run`)")
    meta = read_metadata(folder)
    params = _plant_params(meta, len(robots))
    balloon = np.column_stack([d[c] for c in balloon_columns])
    anchors, payload_anchor = _anchors(params, balloon)
    tensions = np.column_stack([d.get(f"plant.tether{i + 1}.tension", np.full(len(d["time"]), np.nan))
                                for i in range(len(robots))])
    reference = np.column_stack([d[f"mpc.ref.{a}"] for a in "xyz"]) if all(f"mpc.ref.{a}" in d for a in "xyz") else None
    return Scene(d["time"], balloon, np.column_stack([d[c] for c in payload_columns]), reference,
                 np.stack([np.column_stack([d[f"{r}.{a}"] for a in ("x", "y", "theta")]) for r in robots], axis=1),
                 tensions, anchors, payload_anchor, params.balloon.radius, run_label(folder, meta, None))


def _plant_params(meta: dict, robots: int):
    """The plant's geometry for ``robots`` tethers: cosim.parameters defaults with the plant parameters the run set."""
    from dataclasses import replace

    from cosim.parameters import PlantParams

    set_values = meta.get("parameters", {}).get("components", {}).get("plant", {})
    p = PlantParams()
    balloon = replace(p.balloon, **{k.split(".", 1)[1]: float(v) for k, v in set_values.items()
                                    if k in ("balloon.diameter",)})
    tethers = replace(p.tethers, count=robots, **{k.split(".", 1)[1]: float(v) for k, v in set_values.items()
                                    if k in ("tether.attach_elevation", "tether.azimuth_offset", "tether.length")})
    return replace(p, balloon=balloon, tethers=tethers)


def _anchors(params, balloon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tether anchors (K, n, 3), n = params.tethers.count, and the payload anchor (K, 3) from the balloon's pose,
    through cosim.bodies."""
    import casadi as ca

    from cosim import bodies

    r_b, euler = ca.SX.sym("r", 3), ca.SX.sym("e", 3)
    points = bodies.balloon_points(params, r_b, euler)
    n = params.tethers.count
    where = ca.Function("points", [r_b, euler], [ca.horzcat(*points["anchors"]), points["payload_anchor"]])
    many = where.map(len(balloon))
    anchors, payload = many(balloon[:, 0:3].T, balloon[:, 3:6].T)
    return np.array(anchors).T.reshape(len(balloon), n, 3), np.array(payload).T


def frame_times(time: np.ndarray, options: AnimationOptions) -> np.ndarray:
    """The simulated times [s] the frames show: t_0 + k speed / fps, up to the last row."""
    count = int(math.floor((time[-1] - time[0]) * options.fps / options.speed + 1e-9)) + 1
    return time[0] + np.arange(count) * options.speed / options.fps


#: ``progress(frame, frames)``: told after each frame is drawn.
FrameProgress = Callable[[int, int], None]


def clip_options() -> AnimationOptions:
    """The default clip: an MP4, or, without ffmpeg, a GIF (said on stderr: slower and larger)."""
    if shutil.which("ffmpeg") is not None:
        return AnimationOptions()
    print("ffmpeg is not installed: making the animation as a GIF (slower and larger than an MP4; "
          "Debian: apt-get install ffmpeg)", file=sys.stderr)
    return AnimationOptions(gif=True)


def animate(folder: Path, out: Path | None = None, options: AnimationOptions | None = None,
            interrupt: InterruptFlag | None = None, progress: FrameProgress | None = None) -> Path:
    """Write the clip of ``folder`` (default: animation.mp4 or .gif inside it); returns its path.

    An interrupt (checked between frames) raises Interrupted and leaves no partial clip.
    """
    options = options or AnimationOptions()
    options.check()
    scene = load_scene(Path(folder))
    suffix = ".gif" if options.gif else ".mp4"
    out = writable_file(Path(out) if out is not None else Path(folder) / f"animation{suffix}")
    if not options.gif and shutil.which("ffmpeg") is None:
        raise ScenarioError("an MP4 needs ffmpeg (Debian: apt-get install ffmpeg); or make a GIF with --gif")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    figure = plt.figure(figsize=(options.width_px / 100, options.height_px / 100), dpi=100)
    painter = Painter(figure, scene)
    times = frame_times(scene.time, options)
    writer = animation.PillowWriter(fps=options.fps) if options.gif else animation.FFMpegWriter(
        fps=options.fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    partial = out.with_name(out.stem + ".partial" + suffix)
    try:
        with writer.saving(figure, str(partial), dpi=100):
            for k, t in enumerate(times):
                if interrupt is not None:
                    interrupt.raise_if_requested(f"at frame {k} of {len(times)}; no clip was written")
                painter.draw(int(np.searchsorted(scene.time, t - 1e-9)))
                writer.grab_frame()
                if progress is not None:
                    progress(k + 1, len(times))
    except Interrupted:
        partial.unlink(missing_ok=True)
        raise
    except (OSError, RuntimeError, ValueError, IndexError) as error:
        partial.unlink(missing_ok=True)
        if interrupt is not None and interrupt.requested:  # the writer failed to finish an interrupted clip
            raise Interrupted(interrupt.signum, "before the clip was finished; no clip was written") from None
        raise OrchestratorError(f"the animation could not be written to {out}: {error}") from None
    finally:
        plt.close(figure)
    partial.replace(out)
    return out


class Painter:
    """Draws one frame of a Scene onto a 3D axis (fixed limits, so the camera holds still)."""

    def __init__(self, figure, scene: Scene):
        import matplotlib.pyplot as plt

        self.scene = scene
        self.axes = figure.add_subplot(projection="3d")
        self.colours = plt.get_cmap("viridis")
        finite = scene.tensions[np.isfinite(scene.tensions)]
        self.tension_range = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        xy = np.concatenate([scene.robots[:, :, 0:2].reshape(-1, 2), scene.balloon[:, 0:2], scene.payload[:, 0:2]])
        low, high = xy.min(axis=0) - 0.5, xy.max(axis=0) + 0.5
        centre, half = (low + high) / 2, max(high - low) / 2
        self.limits = (centre - half, centre + half, float(scene.balloon[:, 2].max() + scene.radius + 0.3))
        self.sphere = _unit_sphere()
        self.waypoints = None if scene.reference is None else np.unique(np.round(scene.reference, 6), axis=0)
        figure.subplots_adjust(left=0, right=1, bottom=0, top=0.94)

    def draw(self, k: int) -> None:
        """Frame at row k."""
        s, ax = self.scene, self.axes
        ax.cla()
        (x0, y0), (x1, y1), top = self.limits[0], self.limits[1], self.limits[2]
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_zlim(0.0, top)
        ax.set_box_aspect((x1 - x0, y1 - y0, top))
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        gx, gy = np.meshgrid([x0, x1], [y0, y1])
        ax.plot_surface(gx, gy, np.zeros_like(gx), color="0.85", alpha=0.4, zorder=0)
        self._balloon(k)
        self._tethers_and_robots(k)
        self._payload(k)
        error = "" if s.reference is None else f", tracking error {100 * np.linalg.norm(s.payload[k] - s.reference[k]):.1f} cm"
        ax.set_title(f"{s.title}   t = {s.time[k]:.2f} s{error}", fontsize=10)

    def _balloon(self, k: int) -> None:
        from cosim.rotations import rotation_body_to_inertial

        rotation = np.array(rotation_body_to_inertial(self.scene.balloon[k, 3:6]))
        for line in self.sphere:  # meridians and parallels, turned with the balloon
            points = self.scene.balloon[k, 0:3] + self.scene.radius * line @ rotation.T
            self.axes.plot(points[:, 0], points[:, 1], points[:, 2], color="tab:red", linewidth=0.6, alpha=0.7)

    def _tethers_and_robots(self, k: int) -> None:
        s, ax = self.scene, self.axes
        low, high = self.tension_range
        for i in range(s.robots.shape[1]):
            x, y, heading = s.robots[k, i]
            tension = s.tensions[k, i]
            start, end = np.array([x, y, 0.0]), s.anchors[k, i]
            if np.isfinite(tension) and tension > 0:
                colour = self.colours((tension - low) / (high - low) if high > low else 0.5)
                ax.plot(*zip(start, end), color=colour, linewidth=2.0)
            else:
                ax.plot(*zip(start, end), color="0.5", linewidth=1.0, linestyle="--")  # slack
            c, sn = math.cos(heading), math.sin(heading)
            corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]]) * ROBOT_SIZE / 2
            box = corners @ np.array([[c, sn], [-sn, c]]) + [x, y]
            ax.plot(box[:, 0], box[:, 1], np.zeros(5), color="tab:blue", linewidth=1.5)
            ax.plot([x, x + c * ROBOT_SIZE * 0.8], [y, y + sn * ROBOT_SIZE * 0.8], [0, 0], color="tab:blue", linewidth=2.5)
            ax.text(x, y, 0.05, f"{robot_name(i + 1)} {tension:.1f} N", fontsize=7)

    def _payload(self, k: int) -> None:
        s, ax = self.scene, self.axes
        ax.plot(*zip(s.payload_anchor[k], s.payload[k]), color="k", linewidth=1.0)
        ax.scatter(*s.payload[k], color="k", s=25)
        trail = s.payload[max(0, k - 2000):k + 1]
        ax.plot(trail[:, 0], trail[:, 1], trail[:, 2], color="tab:orange", linewidth=1.0, label="payload trail")
        if self.waypoints is not None:
            ax.scatter(self.waypoints[:, 0], self.waypoints[:, 1], self.waypoints[:, 2], marker="x", color="tab:green",
                       s=30, label="reference waypoints")
            ax.legend(loc="upper left", fontsize=7)


def _unit_sphere() -> list[np.ndarray]:
    """Six meridians and five parallels of the unit sphere, as point lists."""
    u = np.linspace(0, 2 * math.pi, 40)
    lines = [np.column_stack([np.cos(u) * math.sin(v), np.sin(u) * math.sin(v), np.full_like(u, math.cos(v))])
             for v in np.linspace(math.pi / 6, 5 * math.pi / 6, 5)]
    lines += [np.column_stack([np.cos(a) * np.sin(u), np.sin(a) * np.sin(u), np.cos(u)]) for a in np.linspace(0, math.pi, 6)[:-1]]
    return lines
