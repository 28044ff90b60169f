"""Wire protocol between the PC and a UGV over a serial link (specified in docs/protocol.md).

A frame on the wire is COBS(body + crc) followed by one 0x00 delimiter, so a
receiver resynchronises at the next 0x00 after any garbage. The body is

    version u8 (= 1) | type u8 | sequence u16 | timestamp_us u32 | payload

little-endian, and crc is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no
reflection, no final xor; check value 0x29B1 on b"123456789") of the body,
big-endian. Payloads:

    COMMAND      (type 1): four wheel angular-velocity references [rad/s], float32 (FL, FR, RL, RR)
    FEEDBACK     (type 2): four measured wheel speeds [rad/s] float32, four encoder counts int32,
                           the sequence number it answers u16, status flags u8
                           (bit 0: watchdog tripped, bit 1: fault)
    INFO_REQUEST (type 3): no payload
    INFO         (type 4): firmware version (major, minor, patch u8), wheels u8, watchdog [ms] u16,
                           encoder counts per revolution u16, wheel radius, lx, ly [m] float32,
                           name (16 bytes ASCII, zero-padded)

``FrameDecoder.feed`` never raises: frames that fail COBS, length, version,
type or CRC checks are dropped and counted; a run of more than MAX_FRAME bytes
without a delimiter is one dropped frame, skipped up to the next delimiter.
The robot's side of all this is firmware/core (C), tested against this module.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass, field

from cobs import cobs

VERSION = 1
TYPE_COMMAND, TYPE_FEEDBACK, TYPE_INFO_REQUEST, TYPE_INFO = 1, 2, 3, 4
FLAG_WATCHDOG, FLAG_FAULT = 0x01, 0x02
NAME_SIZE = 16
_HEADER = struct.Struct("<BBHI")
_COMMAND = struct.Struct("<4f")
_FEEDBACK = struct.Struct("<4f4iHB")
_INFO_REQUEST = struct.Struct("<")
_INFO = struct.Struct(f"<4BHH3f{NAME_SIZE}s")
_PAYLOADS = {TYPE_COMMAND: _COMMAND, TYPE_FEEDBACK: _FEEDBACK, TYPE_INFO_REQUEST: _INFO_REQUEST, TYPE_INFO: _INFO}
DELIMITER = b"\x00"
#: Longest encoded frame accepted; longer runs without a delimiter are discarded.
MAX_FRAME = 128


#: The fastest serial rate a robot link is allowed [bit/s] (USB serial adapters reach a few Mbit/s).
MAX_BAUD = 12_000_000


def baud_problem(baud: object) -> str | None:
    """Why ``baud`` [bit/s] cannot be a link's rate (None if it can): a whole number in 1 .. MAX_BAUD."""
    if isinstance(baud, bool) or not isinstance(baud, int) or not 1 <= baud <= MAX_BAUD:
        return f"must be a whole number of bit/s in 1 .. {MAX_BAUD} (the robots use 115200)"
    return None


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (check value 0x29B1 on b"123456789")."""
    return binascii.crc_hqx(data, 0xFFFF)


@dataclass(frozen=True)
class Command:
    """PC -> robot: wheel speed references [rad/s] (FL, FR, RL, RR)."""

    sequence: int
    timestamp_us: int
    wheel_speeds: tuple[float, float, float, float]


@dataclass(frozen=True)
class Feedback:
    """Robot -> PC: measured wheel speeds [rad/s], encoder counts, answered sequence, status flags."""

    sequence: int
    timestamp_us: int
    wheel_speeds: tuple[float, float, float, float]
    encoder_counts: tuple[int, int, int, int]
    answered_sequence: int
    flags: int

    @property
    def watchdog_tripped(self) -> bool:
        """The robot's watchdog stopped the wheels (no command for 250 ms)."""
        return bool(self.flags & FLAG_WATCHDOG)

    @property
    def fault(self) -> bool:
        """The robot reports a fault."""
        return bool(self.flags & FLAG_FAULT)


@dataclass(frozen=True)
class InfoRequest:
    """PC -> robot: ask for its Info."""

    sequence: int
    timestamp_us: int


@dataclass(frozen=True)
class Info:
    """Robot -> PC: what the firmware is and the geometry it assumes."""

    sequence: int
    timestamp_us: int
    firmware_version: tuple[int, int, int]
    wheels: int
    watchdog_ms: int
    counts_per_revolution: int
    wheel_radius: float  # [m]
    lx: float  # [m]
    ly: float  # [m]
    name: str


Message = Command | Feedback | InfoRequest | Info


def _payload(message: Message) -> tuple[int, bytes]:
    if isinstance(message, Command):
        return TYPE_COMMAND, _COMMAND.pack(*message.wheel_speeds)
    if isinstance(message, Feedback):
        return TYPE_FEEDBACK, _FEEDBACK.pack(*message.wheel_speeds, *message.encoder_counts, message.answered_sequence,
                                             message.flags)
    if isinstance(message, InfoRequest):
        return TYPE_INFO_REQUEST, b""
    return TYPE_INFO, _INFO.pack(*message.firmware_version, message.wheels, message.watchdog_ms,
                                 message.counts_per_revolution, message.wheel_radius, message.lx, message.ly,
                                 message.name.encode("ascii")[:NAME_SIZE])


def encode(message: Message) -> bytes:
    """The frame of ``message`` as sent on the wire (COBS-encoded, 0x00-terminated)."""
    kind, payload = _payload(message)
    body = _HEADER.pack(VERSION, kind, message.sequence & 0xFFFF, message.timestamp_us & 0xFFFFFFFF) + payload
    return cobs.encode(body + crc16_ccitt_false(body).to_bytes(2, "big")) + DELIMITER


def decode_frame(frame: bytes) -> Message | None:
    """One frame without its delimiter -> message, or None if it is invalid in any way."""
    try:
        raw = cobs.decode(frame)
    except cobs.DecodeError:
        return None
    if len(raw) < _HEADER.size + 2:
        return None
    body, crc = raw[:-2], int.from_bytes(raw[-2:], "big")
    if crc16_ccitt_false(body) != crc:
        return None
    version, kind, sequence, timestamp = _HEADER.unpack_from(body)
    layout = _PAYLOADS.get(kind)
    if version != VERSION or layout is None or len(body) != _HEADER.size + layout.size:
        return None
    values = layout.unpack_from(body, _HEADER.size)
    if kind == TYPE_COMMAND:
        return Command(sequence, timestamp, tuple(values))
    if kind == TYPE_FEEDBACK:
        return Feedback(sequence, timestamp, tuple(values[0:4]), tuple(values[4:8]), values[8], values[9])
    if kind == TYPE_INFO_REQUEST:
        return InfoRequest(sequence, timestamp)
    name = values[9].split(b"\0", 1)[0].decode("ascii", "replace")
    return Info(sequence, timestamp, tuple(values[0:3]), values[3], values[4], values[5], values[6], values[7], values[8],
                name)


@dataclass
class FrameDecoder:
    """Stream decoder: feed it bytes as they arrive, get the valid messages; it never raises."""

    frames_ok: int = 0
    frames_dropped: int = 0
    _buffer: bytearray = field(default_factory=bytearray)
    _skipping: bool = False  # after an overlong run: discard up to the next delimiter

    def feed(self, data: bytes) -> list[Message]:
        """Frames completed by ``data``, decoded; invalid frames are counted and dropped."""
        messages = []
        self._buffer.extend(data)
        while True:
            end = self._buffer.find(0)
            if self._skipping:
                if end < 0:
                    self._buffer.clear()
                    return messages
                del self._buffer[: end + 1]
                self._skipping = False
                continue
            if (end < 0 and len(self._buffer) > MAX_FRAME) or end > MAX_FRAME:  # too long without a delimiter
                self.frames_dropped += 1
                self._skipping = True
                del self._buffer[: MAX_FRAME]
                continue
            if end < 0:
                return messages
            frame = bytes(self._buffer[:end])
            del self._buffer[: end + 1]
            if not frame:
                continue  # an empty frame (two delimiters) carries nothing
            message = decode_frame(frame)
            if message is None:
                self.frames_dropped += 1
            else:
                self.frames_ok += 1
                messages.append(message)


def reference_frames() -> list[tuple[str, Message, bytes]]:
    """The protocol's reference frames (docs/protocol.md): name, message, encoded bytes."""
    command = Command(sequence=1, timestamp_us=50_000, wheel_speeds=(1.0, -1.0, 2.5, 0.0))
    feedback = Feedback(sequence=7, timestamp_us=50_250, wheel_speeds=(0.5, -0.5, 2.25, 0.0),
                        encoder_counts=(100, -100, 450, 0), answered_sequence=1, flags=FLAG_WATCHDOG)
    return [("command", command, encode(command)), ("feedback", feedback, encode(feedback))]


def main() -> int:
    """The command line entry point; returns the exit code."""
    print(f"CRC-16/CCITT-FALSE(b'123456789') = 0x{crc16_ccitt_false(b'123456789'):04X}")
    for name, message, frame in reference_frames():
        print(f"{name}: {message}")
        print(f"  frame ({len(frame)} bytes): {frame.hex(' ')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
