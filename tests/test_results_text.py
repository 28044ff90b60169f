"""results.csv's number text: every cell reads back as the very number written, in as few digits as repr's
shortest round-trip text, for any bit pattern; rows with nan or inf and ints of every size stay readable."""

from __future__ import annotations

import math
import random
import re
import struct

from orchestrator.recording import number_row

SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 1e-5, 1e-4, 0.1, 1 / 3,
           1e15, 1e16, 1e17, 2.0 ** 53, 2.0 ** 53 + 2, 123456789.0, 1e21, 1e22, 1e23, 9.999999999999999e22]


def _bits(x: float) -> int:
    return struct.unpack("<q", struct.pack("<d", x))[0]


def _random_floats(count: int, seed: int) -> list[float]:
    """Finite doubles from uniformly random bit patterns (every exponent, subnormals included)."""
    rng = random.Random(seed)
    found: list[float] = []
    while len(found) < count:
        x = struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0]
        if math.isfinite(x):
            found.append(x)
    return found


def _significant_digits(text: str) -> int:
    mantissa = re.split("[eE]", text)[0].lstrip("-").replace(".", "").lstrip("0").rstrip("0")
    return max(1, len(mantissa))


def _cells(row: str) -> list[str]:
    if not row.endswith("\n") or row.count("\n") != 1:
        raise AssertionError(f"not one CSV line: {row!r}")
    return row[:-1].split(",")


def test_every_cell_reads_back_bit_for_bit_in_the_fewest_digits():
    values = SPECIAL + _random_floats(20000, seed=7)
    for start in range(0, len(values), 100):
        chunk = values[start:start + 100]
        cells = _cells(number_row(chunk[0], chunk[1:]))
        assert len(cells) == len(chunk)
        for text, x in zip(cells, chunk):
            assert _bits(float(text)) == _bits(x), (text, repr(x))
            # repr is the shortest round-trip text by Python's definition: no more digits than it needs
            assert _significant_digits(text) == _significant_digits(repr(x)), (text, repr(x))


def test_integers_of_every_size_are_exact():
    ints = [0, 1, -1, 2 ** 31 - 1, -2 ** 31, 2 ** 63 - 1, -2 ** 63, 2 ** 64, -2 ** 70, 10 ** 30]
    cells = _cells(number_row(0.5, ints))
    assert cells[0] == "0.5"
    assert [int(c) for c in cells[1:]] == ints


def test_a_row_with_nan_or_inf_is_still_readable():
    row = [1.25, math.nan, math.inf, -math.inf, -0.0]
    cells = _cells(number_row(2.0, row))
    read = [float(c) for c in cells]
    assert read[0] == 2.0 and read[1] == 1.25
    assert math.isnan(read[2]) and read[3] == math.inf and read[4] == -math.inf
    assert _bits(read[5]) == _bits(-0.0)
    assert "null" not in "".join(cells)


def test_a_value_not_known_yet_is_written_as_before():
    """A None (an output never published) is no number: the row says so rather than inventing one."""
    assert _cells(number_row(0.0, [1.0, None])) == ["0.0", "1.0", "None"]
