"""Robot emulator: a UGV's wheel controller speaking the wire protocol (docs/protocol.md).

It reads COMMAND frames from a file descriptor (a pseudo-terminal or a serial
port), runs the four wheel loops of cosim.wheels in real time, answers every
valid command with a FEEDBACK frame, and stops the wheels when no valid command
has arrived for ``watchdog_timeout`` (reporting it in the flags). Faults can be
injected: ignore (drop) or corrupt a fraction of frames, answer late, stop
answering, or close the port after a time.

Ground truth: the robot's pose in the world is integrated from the wheel speeds
through the mecanum forward kinematics, scaled by (1 - slip), from ``start_pose``
(x, y, theta [m, m, rad]). The encoders see the wheels, not the ground, so with
slip the PC's odometry runs ahead of the truth. With ``truth_log`` (an open text
file) a CSV row "time,x,y,theta,vx,vy" [s, m, m, rad, m/s, m/s] is written at
every answered command (time from the first command).

    python -m cosim.emulator            # opens a pty pair and prints the device path to use
"""

from __future__ import annotations

import argparse
import os
import random
import select
import sys
import time
import tty
from dataclasses import dataclass, field
from typing import TextIO

import numpy as np

from .parameters import NON_NEGATIVE, UgvParams, raise_if_problems
from .wheels import GroundRobot, WheelParams
from .wire import FLAG_WATCHDOG, Command, Feedback, FrameDecoder, Info, InfoRequest, encode

#: What the emulator reports as its firmware version (INFO).
EMULATOR_VERSION = (1, 0, 0)


@dataclass(frozen=True)
class Faults:
    """Fault injection: fractions in [0, 1]; times in seconds from the first valid command (None: never)."""

    drop: float = 0.0  # fraction of received frames ignored
    corrupt: float = 0.0  # fraction of sent frames with one byte flipped
    delay: float = 0.0  # extra latency of every answer [s]
    stop_after: float | None = None  # stop answering (and reading) this long after the first command [s]
    close_after: float | None = None  # close the port this long after the first command [s]
    seed: int = 0

    def __post_init__(self) -> None:
        problems = [f"Faults.{n} = {getattr(self, n)!r}: must be a finite number {NON_NEGATIVE.describe()}"
                    for n in ("drop", "corrupt", "delay") if not NON_NEGATIVE.admits(float(getattr(self, n)))]
        problems += [f"Faults.{n} = {getattr(self, n)!r}: must be <= 1" for n in ("drop", "corrupt") if getattr(self, n) > 1]
        raise_if_problems(problems)


@dataclass
class EmulatorStats:
    """Counters of one emulator run: frames received, dropped, answered, watchdog trips."""
    commands: int = 0
    feedbacks: int = 0
    dropped_on_purpose: int = 0
    corrupted_on_purpose: int = 0
    watchdog_trips: int = 0


@dataclass
class RobotEmulator:
    """A robot speaking the wire protocol: wheel loops, encoders, watchdog, fault injection."""
    fd: int
    wheels: WheelParams = field(default_factory=WheelParams)
    faults: Faults = field(default_factory=Faults)
    tick: float = 0.002  # wheel-loop period [s]
    ugv: UgvParams = field(default_factory=UgvParams)
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    truth_log: TextIO | None = None

    def __post_init__(self) -> None:
        self.robot = GroundRobot(self.ugv, self.wheels, np.array(self.start_pose, dtype=float))
        self.drive = self.robot.drive
        self._first_command: float | None = None
        if self.truth_log is not None:
            self.truth_log.write("time,x,y,theta,vx,vy\n")
        self.decoder = FrameDecoder()
        self.stats = EmulatorStats()
        self.references = np.zeros(4)
        self.watchdog_tripped = False
        self._random = random.Random(self.faults.seed)
        self._pending: list[tuple[float, bytes]] = []  # (send time, frame)
        self._sequence = 0

    def run(self, duration: float | None = None) -> EmulatorStats:
        """Serve until ``duration`` seconds pass, the port closes, or close_after is reached."""
        start = time.monotonic()
        last_command = start
        last_tick = start
        first_command = None  # the fault times count from here
        while True:
            now = time.monotonic()
            if duration is not None and now - start >= duration:
                break
            linked = 0.0 if first_command is None else now - first_command
            if self.faults.close_after is not None and first_command is not None and linked >= self.faults.close_after:
                os.close(self.fd)
                break
            silent = self.faults.stop_after is not None and first_command is not None and linked >= self.faults.stop_after
            readable, _, _ = select.select([self.fd], [], [], self.tick)
            now = time.monotonic()
            if readable and not silent:
                try:
                    data = os.read(self.fd, 4096)
                except OSError:
                    break  # the other side closed the port
                if not data:
                    break
                for message in self.decoder.feed(data):
                    if isinstance(message, Command) and self._accept():
                        last_command = now
                        first_command = now if first_command is None else first_command
                        self._on_command(message, now - start)
                    elif isinstance(message, InfoRequest):
                        self._pending.append((time.monotonic(), encode(self._info(now - start))))
            if now - last_command > self.wheels.watchdog_timeout and not self.watchdog_tripped:
                self.watchdog_tripped = True
                self.stats.watchdog_trips += 1
                self.references = np.zeros(4)
                self.drive.stop()
            self.robot.step(self.references, now - last_tick)
            last_tick = now
            if not silent:
                self._flush(time.monotonic())
        return self.stats

    @property
    def pose(self) -> np.ndarray:
        """The robot's true pose on the ground: x, y [m], theta [rad]."""
        return self.robot.pose

    def _log_truth(self, t: float) -> None:
        if self.truth_log is not None:
            x, y, theta = self.robot.pose
            vx, vy = self.robot.velocity
            self.truth_log.write(f"{t:.6f},{x:.9g},{y:.9g},{theta:.9g},{vx:.9g},{vy:.9g}\n")

    def _accept(self) -> bool:
        if self.faults.drop and self._random.random() < self.faults.drop:
            self.stats.dropped_on_purpose += 1
            return False
        return True

    def _on_command(self, command: Command, t: float) -> None:
        self.stats.commands += 1
        self.references = np.asarray(command.wheel_speeds, dtype=float)
        flags = FLAG_WATCHDOG if self.watchdog_tripped else 0
        self.watchdog_tripped = False
        self._sequence = (self._sequence + 1) & 0xFFFF
        feedback = Feedback(self._sequence, int(t * 1e6) & 0xFFFFFFFF, tuple(float(v) for v in self.drive.speeds),
                            tuple(int(c) for c in self.drive.encoder_counts()), command.sequence, flags)
        frame = encode(feedback)
        if self.faults.corrupt and self._random.random() < self.faults.corrupt:
            corrupted = bytearray(frame)
            position = self._random.randrange(len(frame) - 1)
            corrupted[position] = (corrupted[position] ^ 0x5A) or 0x01
            frame = bytes(corrupted)
            self.stats.corrupted_on_purpose += 1
        self._pending.append((time.monotonic() + self.faults.delay, frame))
        self._first_command = t if self._first_command is None else self._first_command
        self._log_truth(t - self._first_command)

    def _info(self, t: float) -> Info:
        self._sequence = (self._sequence + 1) & 0xFFFF
        return Info(self._sequence, int(t * 1e6) & 0xFFFFFFFF, EMULATOR_VERSION, 4,
                    int(round(self.wheels.watchdog_timeout * 1e3)), self.wheels.counts_per_revolution,
                    self.ugv.wheel_radius, self.ugv.lx, self.ugv.ly, "python-emulator")

    def _flush(self, now: float) -> None:
        while self._pending and self._pending[0][0] <= now:
            _, frame = self._pending.pop(0)
            try:
                os.write(self.fd, frame)
                self.stats.feedbacks += 1
            except OSError:
                self._pending.clear()


def open_pty() -> tuple[int, int, str]:
    """A raw pseudo-terminal pair: (emulator's fd, the other end's fd kept open, device path to use)."""
    emulator_fd, device_fd = os.openpty()
    tty.setraw(device_fd)
    tty.setraw(emulator_fd)
    return emulator_fd, device_fd, os.ttyname(device_fd)


def main(argv: list[str] | None = None) -> int:
    """The command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(prog="cosim robot-emulator", description=__doc__.splitlines()[0])
    parser.add_argument("--port", help="serial device to serve (default: a new pseudo-terminal)")
    parser.add_argument("--duration", type=float, help="stop after this many seconds")
    parser.add_argument("--drop", type=float, default=0.0, help="fraction of received frames ignored")
    parser.add_argument("--corrupt", type=float, default=0.0, help="fraction of answers corrupted")
    parser.add_argument("--delay", type=float, default=0.0, help="extra answer latency [s]")
    parser.add_argument("--stop-after", type=float, help="stop answering this many seconds after the first command")
    parser.add_argument("--close-after", type=float, help="close the port this many seconds after the first command")
    parser.add_argument("--slip", type=float, default=0.0, help="wheel slip fraction in [0, 1)")
    parser.add_argument("--watchdog", type=float, default=0.25, help="watchdog timeout [s]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--start", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "THETA"),
                        help="the robot's true start pose in the world [m, m, rad]")
    parser.add_argument("--truth-log", help="write the true ground pose (CSV) at every answered command")
    args = parser.parse_args(argv)
    try:
        faults = Faults(args.drop, args.corrupt, args.delay, args.stop_after, args.close_after, args.seed)
        wheels = WheelParams(slip=args.slip, watchdog_timeout=args.watchdog)
    except ValueError as error:
        print(f"cosim robot-emulator: error: {error}", file=sys.stderr)
        return 2
    try:
        truth = open(args.truth_log, "w", buffering=1) if args.truth_log else None  # noqa: SIM115 (closed below)
    except OSError as error:
        print(f"cosim robot-emulator: error: --truth-log {args.truth_log}: cannot be written: {error.strerror}",
              file=sys.stderr)
        return 2
    if args.port:
        try:
            fd = os.open(args.port, os.O_RDWR | os.O_NOCTTY)
        except OSError as error:
            print(f"cosim robot-emulator: error: cannot open {args.port}: {error.strerror}", file=sys.stderr)
            return 2
        tty.setraw(fd)
        path = args.port
    else:
        fd, _keep_open, path = open_pty()
    print(path, flush=True)
    try:
        stats = RobotEmulator(fd, wheels, faults, start_pose=tuple(args.start), truth_log=truth).run(args.duration)
    finally:
        if truth is not None:
            truth.close()
    print(f"commands {stats.commands}, answers {stats.feedbacks}, watchdog trips {stats.watchdog_trips}, "
          f"dropped {stats.dropped_on_purpose}, corrupted {stats.corrupted_on_purpose}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
