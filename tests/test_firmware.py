"""The robot firmware (firmware/, C99) against the PC's side: unit tests in C, the C codec against the Python
codec (cosim.wire) through ctypes, the firmware's host simulation under the HIL bench over a pty and over TCP,
and the core built freestanding and for a microcontroller."""

from __future__ import annotations

import ctypes
import sys
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from balloon_app.cli import main
from balloon_app.firmware import make_firmware, start_robot
from balloon_app.hil_bench import hil_bench
from cosim import wire
from orchestrator.results import read_results

from .support import build_folder, hil_bench_that_kept_time, wait_for_handlers

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def firmware_build(tmp_path_factory) -> Path:
    """The firmware's host programs, built once (make -C firmware)."""
    return make_firmware(("all", "lib"), tmp_path_factory.mktemp("firmware"))


@pytest.fixture(scope="session")
def core(firmware_build):
    """The C codec through ctypes (firmware/tests/codec_shim.c)."""
    library = ctypes.CDLL(str(firmware_build / "libugvcore.so"))
    library.shim_encode.restype = ctypes.c_size_t
    library.shim_encode.argtypes = [ctypes.c_int, ctypes.c_uint, ctypes.c_ulong, ctypes.POINTER(ctypes.c_double),
                                    ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t]
    library.shim_decode.restype = ctypes.c_int
    library.shim_decode.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_double),
                                    ctypes.POINTER(ctypes.c_double), ctypes.c_char_p]
    library.shim_stream.restype = ctypes.c_size_t
    library.shim_stream.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_int), ctypes.c_size_t,
                                    ctypes.POINTER(ctypes.c_ulong), ctypes.POINTER(ctypes.c_ulong)]
    library.ugv_crc16.restype = ctypes.c_uint16
    library.ugv_crc16.argtypes = [ctypes.c_char_p, ctypes.c_size_t]
    library.ugv_cobs_encode.restype = ctypes.c_size_t
    library.ugv_cobs_encode.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p, ctypes.c_size_t]
    library.ugv_cobs_decode.restype = ctypes.c_size_t
    library.ugv_cobs_decode.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p, ctypes.c_size_t]
    return library


# -- the C unit tests --------------------------------------------------------------------------------------
def test_the_c_unit_tests_pass(firmware_build):
    done = subprocess.run([str(firmware_build / "test_core")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert " 0 failed" in done.stdout


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_the_c_unit_tests_are_clean_under_valgrind(firmware_build):
    done = subprocess.run(["valgrind", "-q", "--error-exitcode=9", "--leak-check=full", str(firmware_build / "test_core")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr


def test_the_core_needs_no_c_library(firmware_build):
    make_firmware(("freestanding",), firmware_build)
    undefined = (firmware_build / "freestanding" / "undefined.txt").read_text().split()
    assert set(undefined) <= {"memcpy", "memset"}, undefined  # what GCC may call even in freestanding code


def test_the_core_builds_for_a_microcontroller_with_warnings_as_errors(firmware_build):
    if shutil.which("arm-none-eabi-gcc") is None:
        if os.environ.get("COSIM_REQUIRE_CROSS"):
            pytest.fail("arm-none-eabi-gcc is missing, and .ci/run installs it (gcc-arm-none-eabi)")
        pytest.skip("arm-none-eabi-gcc is not installed (apt-get install gcc-arm-none-eabi)")
    make_firmware(("arm",), firmware_build)
    assert len(list((firmware_build / "arm").glob("ugv_*.o"))) == 4


def test_the_arduino_sketch_compiles_against_the_core(firmware_build, tmp_path):
    """C++ of the sketch against stand-ins of the Arduino and ESP32 WiFi headers, in both transports."""
    compiler = shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        pytest.skip("no C++ compiler")
    sketch = REPO / "firmware" / "arduino" / "ugv_firmware"
    for transport in ("-DUGV_TRANSPORT_WIFI", "-DUGV_TRANSPORT_USB"):
        done = subprocess.run([compiler, "-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", transport,
                               f"-I{sketch / 'stubs'}", "-x", "c++", str(sketch / "ugv_firmware.ino")],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr


# -- the C codec against the Python codec --------------------------------------------------------------------
def c_encode(core, message: wire.Message) -> bytes:
    values, name = [0.0] * 10, b""
    if isinstance(message, wire.Command):
        kind, values[:4] = wire.TYPE_COMMAND, message.wheel_speeds
    elif isinstance(message, wire.Feedback):
        kind = wire.TYPE_FEEDBACK
        values = [*message.wheel_speeds, *message.encoder_counts, message.answered_sequence, message.flags]
    elif isinstance(message, wire.InfoRequest):
        kind = wire.TYPE_INFO_REQUEST
    else:
        kind, name = wire.TYPE_INFO, message.name.encode()
        values[:9] = [*message.firmware_version, message.wheels, message.watchdog_ms, message.counts_per_revolution,
                      message.wheel_radius, message.lx, message.ly]
    out = ctypes.create_string_buffer(256)
    n = core.shim_encode(kind, message.sequence, message.timestamp_us, (ctypes.c_double * 10)(*values), name, out, 256)
    return out.raw[:n]


def c_decode(core, frame: bytes) -> wire.Message | None:
    header, values, name = (ctypes.c_double * 3)(), (ctypes.c_double * 10)(), ctypes.create_string_buffer(17)
    if not core.shim_decode(frame, len(frame), header, values, name):
        return None
    kind, sequence, timestamp = int(header[0]), int(header[1]), int(header[2])
    v = list(values)
    if kind == wire.TYPE_COMMAND:
        return wire.Command(sequence, timestamp, tuple(v[:4]))
    if kind == wire.TYPE_FEEDBACK:
        return wire.Feedback(sequence, timestamp, tuple(v[:4]), tuple(int(c) for c in v[4:8]), int(v[8]), int(v[9]))
    if kind == wire.TYPE_INFO_REQUEST:
        return wire.InfoRequest(sequence, timestamp)
    return wire.Info(sequence, timestamp, tuple(int(x) for x in v[:3]), int(v[3]), int(v[4]), int(v[5]), v[6], v[7], v[8],
                     name.value.decode())


f32 = st.floats(width=32, allow_nan=False)
u16, u32 = st.integers(0, 0xFFFF), st.integers(0, 0xFFFFFFFF)
i32, u8 = st.integers(-(2**31), 2**31 - 1), st.integers(0, 255)
messages = st.one_of(
    st.builds(wire.Command, u16, u32, st.tuples(f32, f32, f32, f32)),
    st.builds(wire.Feedback, u16, u32, st.tuples(f32, f32, f32, f32), st.tuples(i32, i32, i32, i32), u16, u8),
    st.builds(wire.InfoRequest, u16, u32),
    st.builds(wire.Info, u16, u32, st.tuples(u8, u8, u8), u8, u16, u16, f32, f32, f32,
              st.text(st.characters(min_codepoint=33, max_codepoint=126), max_size=16)),
)


@settings(max_examples=300, deadline=None)
@given(messages)
def test_random_messages_are_the_same_bytes_in_c_and_python_and_decode_in_both(core, message):
    frame = wire.encode(message)
    assert c_encode(core, message) == frame
    assert c_decode(core, frame[:-1]) == message
    assert wire.decode_frame(frame[:-1]) == message


def test_the_reference_frames_of_the_protocol_document_decode_in_c(core):
    for _, message, frame in wire.reference_frames():
        assert c_decode(core, frame[:-1]) == message
    assert core.ugv_crc16(b"123456789", 9) == wire.crc16_ccitt_false(b"123456789") == 0x29B1


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600))
def test_cobs_and_crc_agree_on_any_bytes(core, data):
    from cobs import cobs

    out = ctypes.create_string_buffer(700)
    n = core.ugv_cobs_encode(data, len(data), out, 700)
    assert out.raw[:n] == cobs.encode(data)
    back = ctypes.create_string_buffer(700)
    length = core.ugv_cobs_decode(out.raw[:n], n, back, 700)
    assert back.raw[:length] == data
    assert core.ugv_crc16(data, len(data)) == wire.crc16_ccitt_false(data)


def c_stream(core, data: bytes) -> tuple[list[int], int, int]:
    types, ok, dropped = (ctypes.c_int * 256)(), ctypes.c_ulong(), ctypes.c_ulong()
    n = core.shim_stream(data, len(data), types, 256, ctypes.byref(ok), ctypes.byref(dropped))
    return list(types[:n]), ok.value, dropped.value


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(messages, st.sampled_from(["intact", "flip", "truncate", "garbage", "overlong"]),
                          st.integers(0, 10_000)), max_size=12))
def test_corrupted_truncated_and_garbled_streams_drop_and_count_alike(core, parts):
    stream = b""
    for message, damage, where in parts:
        frame = wire.encode(message)
        if damage == "flip":
            k = where % (len(frame) - 1)
            frame = frame[:k] + bytes([frame[k] ^ (1 << (where % 8)) or 1]) + frame[k + 1:]
        elif damage == "truncate":
            frame = frame[: where % (len(frame) - 1)] + b"\x00"
        elif damage == "garbage":
            frame = bytes((where * 7 + k) % 255 + 1 for k in range(where % 40)) + b"\x00" + frame
        elif damage == "overlong":
            frame = bytes((where + k) % 255 + 1 for k in range(129 + where % 100)) + b"\x00" + frame
        stream += frame
    python = wire.FrameDecoder()
    decoded = python.feed(stream)
    python_types = [{wire.Command: 1, wire.Feedback: 2, wire.InfoRequest: 3, wire.Info: 4}[type(m)] for m in decoded]
    chunked = wire.FrameDecoder()  # the Python decoder fed in pieces decides the same
    chunks = [m for k in range(0, len(stream), 7) for m in chunked.feed(stream[k:k + 7])]
    assert chunks == decoded and (chunked.frames_ok, chunked.frames_dropped) == (python.frames_ok, python.frames_dropped)
    assert c_stream(core, stream) == (python_types, python.frames_ok, python.frames_dropped)


# -- the firmware's host simulation in the loop ---------------------------------------------------------------
@pytest.fixture()
def bench_builds(built_fmus, firmware_build, tmp_path, monkeypatch):
    """The session's FMUs and firmware build as the build folder (where --hil and --robot firmware look)."""
    folder = build_folder(built_fmus, tmp_path)
    (folder / "firmware").symlink_to(firmware_build)
    monkeypatch.setenv("COSIM_BUILD_DIR", str(folder))
    return folder


@pytest.fixture(scope="module")
def paper_archive(built_fmus, tmp_path_factory):
    from balloon_app.build import pack_source

    source = REPO / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
    return pack_source(source, built_fmus["BalloonPlant"].parent, tmp_path_factory.mktemp("fw") / "paper.ssp")


@pytest.mark.parametrize("link", ["pty", "tcp"])
def test_hil_bench_on_the_firmware_keeps_the_payload_on_the_simulated_track(paper_archive, bench_builds, tmp_path, link):
    """The same bound as the Python emulator's bench (tests/test_hil.py): 2 cm over the first 3 s."""
    results = hil_bench_that_kept_time(lambda k: hil_bench(paper_archive, tmp_path / f"bench{k}", stop_time=3.0,
                                                           program="firmware", link=link))
    assert results["steps"] == 60  # (deadlines are a bench matter: python bench/report.py, not a test)
    assert results["payload_difference_max_m"] < 0.02
    assert results["port"].startswith("socket://127.0.0.1:" if link == "tcp" else "/dev/")


def test_a_stalling_robot_shows_in_the_benchs_round_trip(paper_archive, bench_builds, tmp_path, monkeypatch):
    """The robot program stopped (SIGSTOP) for 50 ms every 0.3 s, as a descheduled robot: the master's
    lateness stays small (it waits for the answer within its step), the round trip the bench reports shows it.
    The stalls come from a shell, not from a thread of this process: a thread needs this process's GIL, which the
    paced master lets go at fixed phases of its step, so its stalls locked on to the steps and ended just as an
    exchange began (4-7 ms round trips, seen on CI)."""
    import balloon_app.hil_bench as bench_module

    stallers = []

    def stalling_robot(*args, **kwargs):
        process, port = start_robot(*args, **kwargs)
        script = f"while kill -STOP {process.pid}; do sleep 0.05; kill -CONT {process.pid}; sleep 0.25; done"
        stallers.append(subprocess.Popen(["sh", "-c", script], stderr=subprocess.DEVNULL))
        return process, port

    monkeypatch.setattr(bench_module, "start_robot", stalling_robot)
    try:
        results = hil_bench(paper_archive, tmp_path / "bench", stop_time=3.0, program="firmware", link="tcp")
    finally:
        for staller in stallers:
            staller.kill()
            staller.wait()
    # each stall overlaps one exchange (the steps are 50 ms apart) for a uniform part of its 50 ms: the largest of
    # about ten is below 20 ms with probability 0.4^10, 1e-4
    assert results["steps"] == 60 and results["round_trip_max_s"] > 0.02
    recorded = read_results(tmp_path / "bench" / "hil")["ugv2.link.round_trip"]
    assert results["round_trip_max_s"] == pytest.approx(recorded[1:].max(), rel=1e-6)


@pytest.mark.parametrize("link", ["pty", "tcp"])
def test_a_killed_firmware_stops_the_run_naming_the_robot(paper_archive, bench_builds, tmp_path, capsys, link):
    robot, port = start_robot("firmware", link, 30.0)
    try:
        def kill_later():
            time.sleep(2.0)
            robot.send_signal(signal.SIGKILL)

        import threading

        threading.Thread(target=kill_later, daemon=True).start()
        code = main(["run", str(paper_archive), "--out", str(tmp_path / "run"), "--hil", f"ugv2={port}",
                     "--stop-time", "10", "--quiet"])
    finally:
        robot.kill()
        robot.wait(timeout=10)
    assert code == 1
    err = capsys.readouterr().err
    assert f"ugv2: fmi2DoStep returned discard: robot on {port}: " in err
    assert "Traceback" not in err
    assert 1.0 < read_results(tmp_path / "run")["time"][-1] < 3.5  # the steps before the kill are kept


def test_robot_check_reports_version_round_trip_and_wheels(bench_builds, capsys):
    robot, port = start_robot("firmware", "tcp", 20.0)
    try:
        code = main(["robot-check", port, "--pings", "50", "--spin", "--spin-speed", "2", "--spin-time", "0.5"])
    finally:
        robot.terminate()
        robot.wait(timeout=10)
    out = capsys.readouterr().out
    assert code == 0, out
    assert "firmware 1.0.0 'firmware-sim', protocol 1" in out
    assert "geometry matches cosim.parameters.UgvParams" in out
    assert "50 of 50 answered" in out and "dropped frames 0" in out
    for wheel in ("FL", "FR", "RL", "RR"):
        assert f"wheel {wheel}: forward ok" in out


def test_robot_check_on_the_python_emulator_and_on_a_silent_port(capsys):
    robot, port = start_robot("emulator", "pty", 20.0)
    try:
        assert main(["robot-check", port, "--pings", "10"]) == 0
    finally:
        robot.terminate()
        robot.wait(timeout=10)
    out = capsys.readouterr().out
    assert "firmware 1.0.0 'python-emulator'" in out and "10 of 10 answered" in out
    nobody, device = os.openpty()  # a port with nothing behind it
    try:
        assert main(["robot-check", os.ttyname(device), "--pings", "3", "--timeout", "0.05"]) == 1
    finally:
        os.close(nobody)
        os.close(device)
    out = capsys.readouterr().out
    assert "no INFO answer within 0.05 s" in out and "3 pings unanswered" in out and "some checks FAILED" in out


def test_ctrl_c_stops_robot_check_and_its_wheels_at_once(bench_builds):
    robot, port = start_robot("firmware", "tcp", 30.0)
    try:
        # SIGINT as a terminal delivers it: not ignored (a background job, as CI's, starts its children ignoring it,
        # and the entry point keeps an ignored signal ignored), and sent once the entry point's handler is in
        check = subprocess.Popen([sys.executable, "-m", "balloon_app", "robot-check", port, "--spin", "--spin-time", "5"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        wait_for_handlers(check, signal.SIGINT)
        time.sleep(1.0)  # pinging, or spinning the first wheel: either way every wheel is commanded to stop
        started = time.monotonic()
        check.send_signal(signal.SIGINT)
        _, err = check.communicate(timeout=30)
        stopped_in = time.monotonic() - started
    finally:
        robot.terminate()
        robot.wait(timeout=10)
    assert check.returncode == 130, err
    assert stopped_in < 1.0  # not after the remaining wheels' 15 s of spinning
    assert "interrupted by SIGINT (the wheels were commanded to stop)" in err and "Traceback" not in err


def children_of(pid: int) -> list[tuple[int, str]]:
    """(pid, command line) of the live processes whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                if int(fields[1]) == pid and fields[0] != "Z":
                    found.append((int(entry.name), (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()))
            except (OSError, IndexError, ValueError):
                continue
    return found


def test_a_stopped_firmware_ends_hil_bench_with_one_line_and_leaves_no_process(paper_archive, bench_builds, tmp_path):
    """SIGSTOP the firmware sim mid-run: the bridge's reply timeout fails the hil run (exit 1, one line naming
    the robot), the simulated half is not started, and the stopped program is killed, not left running."""
    bench = subprocess.Popen([sys.executable, "-m", "balloon_app", "hil-bench", "--scenario", str(paper_archive),
                              "--out", str(tmp_path / "bench"), "--stop-time", "20", "--robot", "firmware"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        robots = []
        while not robots:
            assert time.monotonic() < deadline and bench.poll() is None, "the bench did not start the firmware"
            robots = [pid for pid, command in children_of(bench.pid) if "ugv-firmware-sim" in command]
            time.sleep(0.1)
        while not (tmp_path / "bench" / "hil" / "results.csv").exists():
            assert time.monotonic() < deadline, "the hil run did not start"
            time.sleep(0.1)
        time.sleep(1.0)
        os.kill(robots[0], signal.SIGSTOP)
        out, err = bench.communicate(timeout=120)
    finally:
        if bench.poll() is None:
            bench.kill()
    assert bench.returncode == 1, err
    lines = err.strip().splitlines()
    assert "Traceback" not in err and len(lines) <= 4, err  # the FMU messages' summary, then one line
    assert "the hil run failed" in lines[-1] and "ugv2" in lines[-1] and "simulated run was not started" in lines[-1]
    assert not Path(f"/proc/{robots[0]}").exists() or "Z" in Path(f"/proc/{robots[0]}/stat").read_text().split()[2]
    assert not (tmp_path / "bench" / "simulated").exists()
