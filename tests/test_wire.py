"""The serial wire protocol: CRC, reference frames, resynchronisation, and a fuzzed decoder."""

from __future__ import annotations

import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.wire import (
    FLAG_FAULT,
    FLAG_WATCHDOG,
    Command,
    Feedback,
    FrameDecoder,
    crc16_ccitt_false,
    decode_frame,
    encode,
    reference_frames,
)

# The frames quoted in docs/protocol.md (python -m cosim.wire prints them).
DOC_FRAMES = {
    "command": "04 01 01 01 03 50 c3 01 01 01 03 80 3f 01 03 80 bf 01 03 20 40 01 01 01 03 99 99 00",
    "feedback": "04 01 02 07 03 4a c4 01 01 01 01 02 3f 01 01 02 bf 01 03 10 40 01 01 01 02 64 01 01 07 9c ff ff ff"
    " c2 01 01 01 01 01 01 02 01 04 01 24 57 00",
}


def test_crc_check_value():
    assert crc16_ccitt_false(b"123456789") == 0x29B1


def test_reference_frames_are_stable_and_decode():
    for name, message, frame in reference_frames():
        assert frame.hex(" ") == DOC_FRAMES[name]
        assert frame.endswith(b"\x00") and frame.count(0) == 1
        assert decode_frame(frame[:-1]) == message


def test_decoder_resynchronises_after_garbage_and_counts_drops():
    (_, command, frame), (_, feedback, frame2) = reference_frames()
    decoder = FrameDecoder()
    stream = b"\x13\x37garbage\x00" + frame + b"\xff\xfe" + frame2 + frame2 + frame[:5]
    assert decoder.feed(stream) == [command, feedback]
    assert decoder.frames_dropped == 2  # the garbage, and frame2 with junk glued to its front
    assert decoder.feed(frame[5:]) == [command]  # the frame split across two reads completes


def test_corrupted_and_truncated_frames_are_dropped_never_acted_on():
    _, command, frame = reference_frames()[0]
    for position in range(len(frame) - 1):
        corrupted = bytearray(frame)
        corrupted[position] ^= 0x5A
        if corrupted[position] == 0:
            continue
        decoder = FrameDecoder()
        assert decoder.feed(bytes(corrupted)) == []
        assert decoder.frames_dropped == 1
    decoder = FrameDecoder()
    assert decoder.feed(frame[: len(frame) // 2] + b"\x00") == []
    assert decoder.frames_dropped == 1


def test_flags_name_watchdog_and_fault():
    message = Feedback(1, 2, (0, 0, 0, 0), (0, 0, 0, 0), 1, FLAG_WATCHDOG | FLAG_FAULT)
    decoded = decode_frame(encode(message)[:-1])
    assert decoded.watchdog_tripped and decoded.fault


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_decoder_never_raises_on_arbitrary_bytes(data):
    decoder = FrameDecoder()
    messages = decoder.feed(data)
    assert all(isinstance(m, (Command, Feedback)) for m in messages)


finite = st.floats(allow_nan=False, allow_infinity=False, width=32)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 0xFFFF), st.integers(0, 0xFFFFFFFF), st.tuples(finite, finite, finite, finite),
       st.tuples(*[st.integers(-(2**31), 2**31 - 1)] * 4), st.integers(0, 0xFFFF), st.integers(0, 255))
def test_every_message_round_trips(sequence, timestamp, speeds, counts, answered, flags):
    for message in (Command(sequence, timestamp, speeds),
                    Feedback(sequence, timestamp, speeds, counts, answered, flags)):
        frame = encode(message)
        assert frame.count(0) == 1
        assert FrameDecoder().feed(b"\x00\x00" + frame) == [message]


def test_wrong_version_is_dropped():
    _, command, frame = reference_frames()[0]
    from cobs import cobs

    raw = bytearray(cobs.decode(frame[:-1]))
    raw[0] = 2
    body = bytes(raw[:-2])
    tampered = cobs.encode(body + crc16_ccitt_false(body).to_bytes(2, "big")) + b"\x00"
    assert FrameDecoder().feed(tampered) == []
    assert struct.calcsize("<4f") == 16
