"""``cosim robot-check PORT``: is the robot on the other end of the link ready for the HIL bench?

Over PORT (a serial device, or a pyserial URL such as socket://192.168.4.1:3333 for a robot on WiFi):

1. asks for INFO: firmware version, name, wheels, watchdog, encoder resolution and geometry, and compares the
   geometry with cosim.parameters.UgvParams (the bridge's kinematics);
2. pings: sends zero wheel speeds ``pings`` times at ``interval`` and times each answer (round trip),
   counting the unanswered and the dropped (invalid) frames;
3. with ``spin``: turns each wheel in turn at ``spin_speed`` [rad/s] for ``spin_time`` [s], the others held,
   and checks that the feedback shows that wheel, and only it, turning forwards;
4. commands every wheel to stop.

Exit 0 if every check passed, 1 if one failed (the report says which), 2 if the port cannot be opened.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from orchestrator.errors import OrchestratorError, ScenarioError
from orchestrator.interrupts import InterruptFlag

from cosim.wire import baud_problem

WHEELS = ("FL", "FR", "RL", "RR")


@dataclass(frozen=True)
class CheckOptions:
    """How hard robot-check looks: pings, timing and the optional wheel spin."""

    pings: int = 20
    interval: float = 0.05  # [s] between pings (the paper's 20 Hz)
    timeout: float = 0.2  # [s] longest wait for one answer
    spin: bool = False
    spin_speed: float = 2.0  # [rad/s]: slow enough for a robot on the bench, wheels off the ground
    spin_time: float = 1.0  # [s] per wheel
    baud: int = 115200


@dataclass
class CheckReport:
    """What robot-check found: lines to print and whether everything passed."""

    lines: list[str] = field(default_factory=list)
    passed: bool = True

    def fail(self, line: str) -> None:
        """Record a failed check."""
        self.lines.append(line)
        self.passed = False


class Link:
    """Request and answer over the wire protocol (cosim.wire), with the round trip of each answer."""

    def __init__(self, port: str, baud: int, interrupt: InterruptFlag):
        import serial

        from cosim import wire

        self.wire = wire
        self.interrupt = interrupt
        self.decoder = wire.FrameDecoder()
        self.sequence = 0
        try:
            self.serial = serial.serial_for_url(port, baudrate=baud, timeout=0)
        except (serial.SerialException, ValueError) as error:
            raise ScenarioError(f"cannot open {port!r}: {error}") from None

    def ask(self, message_type: type, timeout: float, **fields) -> tuple[object | None, float]:
        """Send one message (the next sequence number); the answer and the round trip [s], or (None, timeout)."""
        self.interrupt.raise_if_requested("(the wheels were commanded to stop)")
        self.sequence = (self.sequence + 1) & 0xFFFF
        message = message_type(self.sequence, int(time.monotonic() * 1e6) & 0xFFFFFFFF, **fields)
        started = time.perf_counter()
        try:
            self.serial.write(self.wire.encode(message))
            while time.perf_counter() - started < timeout:
                for answer in self.decoder.feed(self.serial.read(4096)):
                    if self._answers(answer, message):
                        return answer, time.perf_counter() - started
                time.sleep(0.0001)
        except OSError as error:
            raise OrchestratorError(f"the link was lost: {error}") from None
        return None, timeout

    def _answers(self, answer: object, request: object) -> bool:
        if isinstance(request, self.wire.InfoRequest):
            return isinstance(answer, self.wire.Info)
        return isinstance(answer, self.wire.Feedback) and answer.answered_sequence == request.sequence

    def command(self, speeds: tuple[float, float, float, float], timeout: float):
        """One command; its feedback (or None) and the round trip [s]."""
        return self.ask(self.wire.Command, timeout, wheel_speeds=speeds)

    def close(self) -> None:
        """Stop every wheel (also after an interrupt) and close the port."""
        try:
            self.serial.write(self.wire.encode(self.wire.Command((self.sequence + 1) & 0xFFFF, 0, (0.0, 0.0, 0.0, 0.0))))
            self.serial.close()
        except OSError:
            pass


def check_robot(port: str, options: CheckOptions, interrupt: InterruptFlag | None = None) -> CheckReport:
    """Run the checks of the module docstring against the robot on ``port``.

    An interrupt (checked before every command) stops the checks, commands every wheel to stop and
    raises Interrupted.
    """
    if options.pings < 1 or not (options.interval >= 0 and options.timeout > 0 and options.spin_time > 0):
        raise ScenarioError("--pings must be >= 1, --interval >= 0, --timeout and --spin-time > 0 s")
    if not (math.isfinite(options.spin_speed) and 0 < options.spin_speed <= 20.0):
        raise ScenarioError(f"--spin-speed {options.spin_speed!r} rad/s: must be in (0, 20]")
    if baud_problem(options.baud):
        raise ScenarioError(f"--baud {options.baud}: {baud_problem(options.baud)}")
    link = Link(port, options.baud, interrupt or InterruptFlag())
    report = CheckReport([f"robot on {port}:"])
    try:
        _check_info(link, options, report)
        _check_pings(link, options, report)
        if options.spin:
            for wheel in range(len(WHEELS)):
                _check_wheel(link, options, wheel, report)
    finally:
        link.close()
    report.lines.append("all checks passed" if report.passed else "some checks FAILED")
    return report


def _check_info(link: Link, options: CheckOptions, report: CheckReport) -> None:
    from cosim.parameters import UgvParams

    info, _ = link.ask(link.wire.InfoRequest, options.timeout)
    if info is None:
        report.fail(f"  no INFO answer within {options.timeout:g} s (a firmware without INFO, or no robot)")
        return
    version = ".".join(map(str, info.firmware_version))
    report.lines.append(f"  firmware {version} '{info.name}', protocol {link.wire.VERSION}, {info.wheels} wheels, "
                        f"watchdog {info.watchdog_ms} ms, {info.counts_per_revolution} counts/rev")
    expected = UgvParams()
    geometry = {"wheel_radius": (info.wheel_radius, expected.wheel_radius), "lx": (info.lx, expected.lx),
                "ly": (info.ly, expected.ly)}
    differing = [f"{k} {got:g} m (bridge: {want:g} m)" for k, (got, want) in geometry.items()
                 if not math.isclose(got, want, rel_tol=1e-6)]
    if differing:
        report.fail("  geometry differs from cosim.parameters.UgvParams: " + ", ".join(differing))
    else:
        report.lines.append(f"  geometry matches cosim.parameters.UgvParams (r = {info.wheel_radius:g} m, "
                            f"lx = {info.lx:g} m, ly = {info.ly:g} m)")
    if info.wheels != len(WHEELS):
        report.fail(f"  {info.wheels} wheels: the bridge drives {len(WHEELS)}")


def _check_pings(link: Link, options: CheckOptions, report: CheckReport) -> None:
    times, unanswered, watchdog = [], 0, False
    for _ in range(options.pings):
        feedback, elapsed = link.command((0.0, 0.0, 0.0, 0.0), options.timeout)
        if feedback is None:
            unanswered += 1
        else:
            times.append(elapsed)
            watchdog = watchdog or feedback.watchdog_tripped
        time.sleep(max(0.0, options.interval - elapsed))
    answered = options.pings - unanswered
    if times:
        times.sort()
        p99 = times[min(len(times) - 1, int(0.99 * len(times)))]
        report.lines.append(f"  round trip: median {1e3 * times[len(times) // 2]:.2f} ms, p99 {1e3 * p99:.2f} ms, "
                            f"max {1e3 * times[-1]:.2f} ms; {answered} of {options.pings} answered; "
                            f"dropped frames {link.decoder.frames_dropped}")
    if unanswered or link.decoder.frames_dropped:
        report.fail(f"  {unanswered} pings unanswered within {options.timeout:g} s, "
                    f"{link.decoder.frames_dropped} invalid frames received")
    if watchdog:
        report.lines.append("  (the robot's watchdog had stopped the wheels before the first ping: as it should)")


def _check_wheel(link: Link, options: CheckOptions, wheel: int, report: CheckReport) -> None:
    speeds = tuple(options.spin_speed if k == wheel else 0.0 for k in range(len(WHEELS)))
    first = last = None
    started = time.monotonic()
    while time.monotonic() - started < options.spin_time:
        feedback, elapsed = link.command(speeds, options.timeout)
        if feedback is not None:
            first = first or feedback
            last = feedback
        time.sleep(max(0.0, options.interval - elapsed))
    for _ in range(int(0.5 / options.interval) + 1):  # stop, and let the wheel come to rest
        link.command((0.0, 0.0, 0.0, 0.0), options.timeout)
        time.sleep(options.interval)
    name = WHEELS[wheel]
    if first is None or last is None:
        report.fail(f"  wheel {name}: no feedback while spinning")
        return
    moved = [last.encoder_counts[k] - first.encoder_counts[k] for k in range(len(WHEELS))]
    measured = last.wheel_speeds[wheel]
    others = max(abs(moved[k]) for k in range(len(WHEELS)) if k != wheel)
    if measured > 0.5 * options.spin_speed and moved[wheel] > 0 and others <= 0.05 * abs(moved[wheel]):
        report.lines.append(f"  wheel {name}: forward ok (commanded {options.spin_speed:g} rad/s, measured "
                            f"{measured:.2f} rad/s, {moved[wheel]:+d} counts)")
    else:
        report.fail(f"  wheel {name}: commanded {options.spin_speed:g} rad/s forwards, measured {measured:.2f} rad/s, "
                    f"counts moved {moved} (FL, FR, RL, RR): check its wiring, direction and encoder")
