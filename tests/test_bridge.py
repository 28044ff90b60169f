"""The serial bridge (UgvSerialBridge.fmu, native C: Ugv.fmu's interface over the wire protocol) against the
robot emulator, loaded in this process as any FMI host would."""

from __future__ import annotations

import os
import threading
import time

import pytest
from fmpy import read_model_description

from cosim.emulator import Faults, RobotEmulator, open_pty
from cosim.wheels import WheelParams
from orchestrator.errors import FmuCallError
from orchestrator.fmu import Fmu

DT = 0.05


@pytest.fixture(scope="module")
def bridge_fmu(built_fmus):
    fmu = Fmu(built_fmus["UgvSerialBridge"])
    yield fmu
    fmu.cleanup()


def emulated_robot(faults: Faults = Faults(), duration: float = 3.0):
    emulator_fd, device_fd, path = open_pty()
    emulator = RobotEmulator(emulator_fd, WheelParams(), faults)
    thread = threading.Thread(target=emulator.run, args=(duration,), daemon=True)
    thread.start()
    return emulator, thread, device_fd, path


def bridge_on(fmu: Fmu, path: str, **values):
    """An initialised instance of the bridge on ``path`` with ``values`` set."""
    instance = fmu.instantiate("robot")
    instance.set_values({"port": path, **values})
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    return instance


def value(instance, name: str):
    return instance.get_values([name])[name]


def test_bridge_has_every_variable_of_the_ugv_fmu(built_fmus):
    def described(name):
        return {(v.name, v.causality, v.unit) for v in read_model_description(str(built_fmus[name])).modelVariables}

    ugv, bridge = described("Ugv"), described("UgvSerialBridge")
    assert ugv <= bridge
    assert {v[0] for v in bridge - ugv} == {"port", "baud", "reply_timeout", "link.round_trip", "link.frames_dropped"}


def test_odometry_follows_the_commanded_motion_in_real_time(bridge_fmu):
    emulator, thread, device_fd, path = emulated_robot(duration=2.5)
    bridge = bridge_on(bridge_fmu, path, x0=1.0, y0=2.0, reply_timeout=1.0)  # the emulator is a thread: late under load
    bridge.set_values({"ax": 0.1})
    started = time.monotonic()
    for k in range(30):  # 1.5 s, paced like the real-time master
        bridge.do_step(k * DT, DT)
        time.sleep(max(0.0, started + (k + 1) * DT - time.monotonic()))
    x, vx, y = value(bridge, "x"), value(bridge, "vx"), value(bridge, "y")
    round_trip, dropped = value(bridge, "link.round_trip"), value(bridge, "link.frames_dropped")
    bridge.terminate()
    bridge.free()
    thread.join(timeout=5)
    os.close(device_fd)
    # Ideal: vx = 0.15 m/s and x = 1.1125 m after 1.5 s at 0.1 m/s^2; the wheel loops lag a little.
    assert vx == pytest.approx(0.15, abs=0.02)
    assert x - 1.0 == pytest.approx(0.1125, abs=0.03)
    assert abs(y - 2.0) < 1e-3
    assert emulator.stats.commands >= 31  # 30 steps and the stop at fmi2Terminate
    assert 0.0 < round_trip < 1.0 and dropped == 0  # the link's health, as the live view shows it


def test_terminate_commands_the_wheels_to_stop(bridge_fmu):
    emulator, thread, device_fd, path = emulated_robot(duration=20.0)
    bridge = bridge_on(bridge_fmu, path, reply_timeout=5.0)
    bridge.set_values({"ax": 0.5})
    for k in range(10):
        bridge.do_step(k * DT, DT)
    assert emulator.stats.commands == 10 and max(abs(w) for w in emulator.references) > 0.5
    bridge.terminate()
    deadline = time.monotonic() + 10.0  # the emulator is a thread of this process: slow under load
    while emulator.stats.commands < 11 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert emulator.stats.commands == 11 and list(emulator.references) == [0.0, 0.0, 0.0, 0.0]
    bridge.free()
    thread.join(timeout=5)
    os.close(device_fd)


def test_lost_link_is_a_discarded_step_naming_robot_port_and_time(bridge_fmu):
    emulator, thread, device_fd, path = emulated_robot(Faults(stop_after=0.3), duration=1.0)
    bridge = bridge_on(bridge_fmu, path, reply_timeout=0.05)
    with pytest.raises(FmuCallError, match=rf"discard.*robot on {path}: no feedback within 0.05 s at t = [0-9.]+ s"):
        for k in range(40):
            bridge.do_step(k * DT, DT)
            time.sleep(DT)
    bridge.terminate()
    bridge.free()
    thread.join(timeout=5)
    os.close(device_fd)


def test_corrupted_answers_are_dropped_and_counted_not_acted_on(bridge_fmu):
    emulator, thread, device_fd, path = emulated_robot(Faults(corrupt=1.0), duration=3.0)
    bridge = bridge_on(bridge_fmu, path, reply_timeout=1.0)  # long enough for a corrupted answer to arrive under load
    with pytest.raises(FmuCallError, match="bad frames dropped"):
        bridge.do_step(0.0, DT)
    assert value(bridge, "link.frames_dropped") >= 1 and value(bridge, "x") == 0.0
    bridge.terminate()
    bridge.free()
    thread.join(timeout=5)
    os.close(device_fd)


@pytest.mark.parametrize("port, message", [
    ("/dev/does-not-exist", "cannot open the robot's port '/dev/does-not-exist': No such file or directory"),
    ("/dev/null", "cannot open the robot's port '/dev/null': not a serial device"),
    ("socket://127.0.0.1", "must read socket://HOST:PORT"),
    ("", "port is empty"),
])
def test_a_port_that_cannot_be_opened_is_refused_at_initialisation(bridge_fmu, port, message):
    with pytest.raises(FmuCallError, match=message):
        bridge_on(bridge_fmu, port)


def test_a_tcp_port_nobody_listens_on_is_refused_at_initialisation(bridge_fmu):
    import socket

    with socket.socket() as probe:  # a free port, then closed: nothing listens there
        probe.bind(("127.0.0.1", 0))
        free = probe.getsockname()[1]
    with pytest.raises(FmuCallError, match=f"cannot open the robot's port 'socket://127.0.0.1:{free}': Connection refused"):
        bridge_on(bridge_fmu, f"socket://127.0.0.1:{free}")


@pytest.mark.parametrize("values, message", [({"baud": 0}, "baud = 0"), ({"baud": 13_000_000}, "baud = 13000000"),
                                             ({"reply_timeout": 0.0}, "reply_timeout = 0.0")])
def test_link_parameters_outside_their_range_are_refused(bridge_fmu, values, message):
    with pytest.raises(FmuCallError, match=message):
        bridge_on(bridge_fmu, "/dev/null", **values)


def test_closed_port_is_a_discarded_step_naming_robot_port_and_time(bridge_fmu):
    emulator, thread, device_fd, path = emulated_robot(Faults(close_after=0.3), duration=2.0)
    bridge = bridge_on(bridge_fmu, path, reply_timeout=1.0)  # a late answer under load is not the closed port
    with pytest.raises(FmuCallError, match=rf"robot on {path}: (link lost|no feedback within 1(\.0)? s) at t = [0-9.]+ s"):
        for k in range(40):
            bridge.do_step(k * DT, DT)
            time.sleep(DT)
    assert k >= 4  # it worked until the port closed
    bridge.terminate()
    bridge.free()
    thread.join(timeout=5)
    os.close(device_fd)
