"""The serial bridge (Ugv.fmu's interface over the wire protocol) against the robot emulator."""

from __future__ import annotations

import os
import threading
import time

import pytest

from cosim.emulator import Faults, RobotEmulator, open_pty
from cosim.fmi.bridge_component import BridgeComponent
from cosim.fmi.component import StepError
from cosim.fmi.ugv_component import UgvComponent
from cosim.wheels import WheelParams

DT = 0.05


def emulated_robot(faults: Faults = Faults(), duration: float = 3.0):
    emulator_fd, device_fd, path = open_pty()
    emulator = RobotEmulator(emulator_fd, WheelParams(), faults)
    thread = threading.Thread(target=emulator.run, args=(duration,), daemon=True)
    thread.start()
    return emulator, thread, device_fd, path


def bridge_on(path: str, **values) -> BridgeComponent:
    bridge = BridgeComponent()
    bridge.set("port", path)
    for name, value in values.items():
        bridge.set(name, value)
    bridge.initialize()
    return bridge


def test_bridge_has_every_variable_of_the_ugv_fmu():
    ugv = {(v.name, v.causality, v.unit) for v in UgvComponent().variables}
    bridge = {(v.name, v.causality, v.unit) for v in BridgeComponent().variables}
    assert ugv <= bridge
    assert {v.name for v in BridgeComponent().variables} - {v.name for v in UgvComponent().variables} == {
        "port", "baud", "reply_timeout", "link.round_trip", "link.frames_dropped"}


def test_odometry_follows_the_commanded_motion_in_real_time():
    emulator, thread, device_fd, path = emulated_robot(duration=2.5)
    bridge = bridge_on(path, x0=1.0, y0=2.0, reply_timeout=1.0)  # the emulator is a thread here: under load it is late
    bridge.set("ax", 0.1)
    started = time.monotonic()
    for k in range(30):  # 1.5 s, paced like the real-time master
        bridge.step(k * DT, DT)
        time.sleep(max(0.0, started + (k + 1) * DT - time.monotonic()))
    x, vx, y = bridge.get("x"), bridge.get("vx"), bridge.get("y")
    round_trip, dropped = bridge.get("link.round_trip"), bridge.get("link.frames_dropped")
    bridge.terminate()
    thread.join(timeout=5)
    os.close(device_fd)
    # Ideal: vx = 0.15 m/s and x = 1.1125 m after 1.5 s at 0.1 m/s^2; the wheel loops lag a little.
    assert vx == pytest.approx(0.15, abs=0.02)
    assert x - 1.0 == pytest.approx(0.1125, abs=0.03)
    assert abs(y - 2.0) < 1e-3
    assert emulator.stats.commands >= 30
    assert 0.0 < round_trip < 1.0 and dropped == 0  # the link's health, as the live view shows it


def test_lost_link_is_an_error_naming_robot_port_and_time():
    emulator, thread, device_fd, path = emulated_robot(Faults(stop_after=0.3), duration=1.0)
    bridge = bridge_on(path, reply_timeout=0.05)
    with pytest.raises(StepError, match=rf"robot on {path}: no feedback within 0.05 s at t = [0-9.]+ s"):
        for k in range(40):
            bridge.step(k * DT, DT)
            time.sleep(DT)
    bridge.terminate()
    thread.join(timeout=5)
    os.close(device_fd)


def test_corrupted_answers_are_dropped_and_counted_not_acted_on():
    emulator, thread, device_fd, path = emulated_robot(Faults(corrupt=1.0), duration=3.0)
    bridge = bridge_on(path, reply_timeout=1.0)  # long enough for a corrupted answer to arrive under load
    with pytest.raises(StepError, match="bad frames dropped"):
        bridge.step(0.0, DT)
    assert bridge._decoder.frames_dropped >= 1 and bridge.get("x") == 0.0
    bridge.terminate()
    thread.join(timeout=5)
    os.close(device_fd)


def test_a_port_that_cannot_be_opened_is_refused_at_initialisation():
    bridge = BridgeComponent()
    bridge.set("port", "/dev/does-not-exist")
    with pytest.raises(Exception, match="cannot open the robot's port '/dev/does-not-exist'"):
        bridge.initialize()


def test_closed_port_is_an_error_naming_robot_port_and_time():
    emulator, thread, device_fd, path = emulated_robot(Faults(close_after=0.3), duration=2.0)
    bridge = bridge_on(path, reply_timeout=1.0)  # a late answer under load is not the closed port
    with pytest.raises(StepError, match=rf"robot on {path}: (link lost|no feedback within 1(\.0)? s) at t = [0-9.]+ s"):
        for k in range(40):
            bridge.step(k * DT, DT)
            time.sleep(DT)
    assert k >= 4  # it worked until the port closed
    bridge.terminate()
    thread.join(timeout=5)
    os.close(device_fd)
