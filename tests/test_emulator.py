"""The robot emulator on a pseudo-terminal: answers, wheel loops, watchdog, injected faults."""

from __future__ import annotations

import os
import select
import threading
import time

import numpy as np
import pytest

from cosim.emulator import Faults, RobotEmulator, open_pty
from cosim.wheels import WheelDrive, WheelParams
from cosim.wire import Command, Feedback, FrameDecoder, encode


class Link:
    """The PC side of a pty with an emulator thread on the other side."""

    def __init__(self, faults: Faults = Faults(), duration: float = 2.0, wheels: WheelParams = WheelParams(),
                 truth_log=None):
        emulator_fd, self.fd, _ = open_pty()
        self.emulator = RobotEmulator(emulator_fd, wheels, faults, truth_log=truth_log)
        self.thread = threading.Thread(target=self.emulator.run, args=(duration,), daemon=True)
        self.thread.start()
        self.decoder = FrameDecoder()
        self.sequence = 0

    def send(self, speeds) -> None:
        self.sequence += 1
        os.write(self.fd, encode(Command(self.sequence, int(time.monotonic() * 1e6) & 0xFFFFFFFF, tuple(speeds))))

    def receive(self, timeout: float = 0.1) -> list[Feedback]:
        deadline = time.monotonic() + timeout
        messages = []
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.fd], [], [], max(0.0, deadline - time.monotonic()))
            if ready:
                messages += self.decoder.feed(os.read(self.fd, 4096))
                if messages:
                    break
        return messages

    def close(self) -> None:
        self.thread.join(timeout=5)
        os.close(self.fd)


def test_wheel_loop_tracks_its_reference_with_the_motor_lag():
    drive = WheelDrive()
    drive.step(np.array([10.0, -5.0, 0.0, 2.0]), 0.5)
    assert drive.speeds == pytest.approx([10.0, -5.0, 0.0, 2.0], abs=0.05)
    drive.step(np.array([10.0, -5.0, 0.0, 2.0]), 1.0)
    counts = drive.encoder_counts()
    assert counts[0] > 0 > counts[1] and counts[2] == 0  # encoder follows the angle, quantised


def test_every_command_is_answered_and_wheels_follow():
    link = Link(duration=1.0)
    answers = []
    started = time.monotonic()
    for k in range(20):  # 20 Hz for 1 s
        link.send([4.0, -4.0, 4.0, -4.0])
        answers += link.receive(0.05)
        time.sleep(max(0.0, started + (k + 1) * 0.05 - time.monotonic()))
    link.close()
    assert len(answers) >= 15
    assert answers[-1].answered_sequence == link.sequence or answers[-1].answered_sequence >= link.sequence - 1
    assert answers[-1].wheel_speeds == pytest.approx([4.0, -4.0, 4.0, -4.0], abs=0.2)
    assert not answers[-1].watchdog_tripped


def test_watchdog_stops_the_wheels_when_the_pc_goes_silent():
    link = Link(duration=1.5)
    for _ in range(6):
        link.send([6.0, 6.0, 6.0, 6.0])
        link.receive(0.05)
        time.sleep(0.05)
    time.sleep(0.6)  # silent for longer than the 250 ms watchdog
    link.send([6.0, 6.0, 6.0, 6.0])
    answer = link.receive(0.2)
    link.close()
    assert link.emulator.stats.watchdog_trips >= 1  # (it trips again while the test waits for the thread)
    assert answer and answer[0].watchdog_tripped
    assert max(abs(s) for s in answer[0].wheel_speeds) < 0.5  # the wheels had stopped


def test_dropped_and_corrupted_frames_are_not_answered_or_are_rejected():
    link = Link(Faults(drop=0.5, corrupt=0.5, seed=3), duration=1.0)
    for _ in range(40):
        link.send([1.0, 1.0, 1.0, 1.0])
        link.receive(0.02)
    link.close()
    stats = link.emulator.stats
    assert stats.dropped_on_purpose > 5 and stats.corrupted_on_purpose > 3
    assert link.decoder.frames_dropped == stats.corrupted_on_purpose  # every corrupted answer is caught
    assert link.decoder.frames_ok == stats.feedbacks - stats.corrupted_on_purpose


def test_stop_answering_fault():
    link = Link(Faults(stop_after=1.0), duration=3.0)
    link.send([1.0, 1.0, 1.0, 1.0])
    assert link.receive(0.9)  # answered before stop_after (generous: the thread may be slow to run under load)
    time.sleep(1.2)  # past stop_after
    link.send([1.0, 1.0, 1.0, 1.0])
    assert link.receive(0.2) == []
    link.close()


def test_close_port_fault_ends_the_link():
    link = Link(Faults(close_after=1.0), duration=4.0)
    link.send([1.0, 1.0, 1.0, 1.0])
    assert link.receive(0.9)  # answered before close_after (generous: the thread may be slow to run under load)
    link.thread.join(timeout=5)
    assert not link.thread.is_alive()  # the emulator closed its end and stopped
    with pytest.raises(OSError):
        for _ in range(50):
            link.send([1.0, 1.0, 1.0, 1.0])  # writing to a pty whose other end is closed fails
            time.sleep(0.01)
            if not link.receive(0.01):
                raise OSError("no answer from a closed port")
    os.close(link.fd)


@pytest.mark.parametrize("slip", [0.0, 0.25])
def test_slip_makes_the_ground_lag_the_encoders(slip):
    """Straight ahead (all wheels equal): odometry from the encoders gives r * angle; the true
    ground distance is (1 - slip) times that (the encoders see the wheels, not the ground)."""
    import io

    from cosim.parameters import UgvParams

    log = io.StringIO()
    link = Link(duration=1.0, wheels=WheelParams(slip=slip), truth_log=log)
    started = time.monotonic()
    for k in range(16):
        link.send([5.0, 5.0, 5.0, 5.0])
        link.receive(0.04)
        time.sleep(max(0.0, started + (k + 1) * 0.05 - time.monotonic()))
    link.close()
    odometry = UgvParams().wheel_radius * link.emulator.drive.angles.mean()
    x_true, y_true, theta_true = link.emulator.pose
    assert odometry > 0.1
    assert x_true == pytest.approx((1.0 - slip) * odometry, rel=0.02)
    assert abs(y_true) < 1e-9 and abs(theta_true) < 1e-9
    rows = log.getvalue().splitlines()
    assert rows[0] == "time,x,y,theta,vx,vy" and len(rows) >= 12
    assert float(rows[-1].split(",")[1]) <= x_true + 1e-9
