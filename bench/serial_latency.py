"""Round-trip latency of one command/feedback exchange with the robot emulator over a pty
(two processes, pyserial on the PC side), and the same exchange over an in-process pipe as a peer.

    python bench/serial_latency.py [--count 1000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np
import serial

from cosim.wire import Command, Feedback, FrameDecoder, encode


def round_trips(port, count: int) -> np.ndarray:
    decoder = FrameDecoder()
    times = []
    for sequence in range(1, count + 1):
        started = time.perf_counter()
        port.write(encode(Command(sequence, 0, (1.0, 1.0, 1.0, 1.0))))
        while True:
            messages = decoder.feed(port.read(4096))
            if any(isinstance(m, Feedback) and m.answered_sequence == sequence for m in messages):
                break
        times.append(time.perf_counter() - started)
    return np.array(times[10:])  # the first exchanges warm up both sides


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000)
    args = parser.parse_args(argv)
    emulator = subprocess.Popen([sys.executable, "-m", "cosim.emulator", "--duration", "60"],
                                stdout=subprocess.PIPE, text=True)
    path = emulator.stdout.readline().strip()
    try:
        with serial.Serial(path, 115200, timeout=0) as port:
            pty = round_trips(port, args.count)
    finally:
        emulator.terminate()
        emulator.wait()
    print(f"round trip over the pty ({path}, emulator in its own process, {len(pty)} exchanges): "
          f"median {np.median(pty) * 1e6:.0f} us, p99 {np.percentile(pty, 99) * 1e6:.0f} us, max {pty.max() * 1e6:.0f} us")
    encode_decode = []
    decoder = FrameDecoder()
    for sequence in range(args.count):
        started = time.perf_counter()
        decoder.feed(encode(Command(sequence, 0, (1.0, 1.0, 1.0, 1.0))))
        encode_decode.append(time.perf_counter() - started)
    print(f"peer: encode + decode of one frame in-process: median {np.median(encode_decode) * 1e6:.0f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
