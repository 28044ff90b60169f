"""The waypoint table's text form (csrc/waypoints.c, one parser for Mpc.fmu and cosim.reference): what it keeps,
what it refuses, and that both hosts of the parser say the same.

Independent expectations: rows written from numbers (Python's repr, which round-trips) parse back to those numbers
exactly, whatever the separators, blanks and row lengths; the reference holds each row from its time until the
next (a zero-order hold), the first row before it; a bad row is named with its number and text.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.errors import ParameterError
from cosim.reference import WaypointTable

FINITE = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@st.composite
def tables(draw) -> tuple[list[float], list[tuple[float, float, float]], str]:
    """(times, positions, text): strictly increasing times, rows joined by ';' or new lines, numbers by blanks or
    commas, with blanks around."""
    steps = draw(st.lists(st.floats(min_value=1e-3, max_value=100.0), min_size=1, max_size=12))
    times = list(np.cumsum(steps) - steps[0] + draw(st.floats(min_value=-50.0, max_value=50.0)))
    positions = [tuple(draw(FINITE) for _ in range(3)) for _ in times]
    rows = []
    for t, p in zip(times, positions):
        separator = draw(st.sampled_from([" ", ",", ", ", "\t", "  "]))
        rows.append(draw(st.sampled_from(["", " ", "\t"])) + separator.join(repr(float(v)) for v in (t, *p)))
    joiners = [draw(st.sampled_from([";", "\n", "; ", " ;\n", ";;"])) for _ in rows[1:]]
    text = rows[0] + "".join(j + r for j, r in zip(joiners, rows[1:])) + draw(st.sampled_from(["", ";", "\n"]))
    return [float(t) for t in times], positions, text


@settings(max_examples=200, deadline=None)
@given(tables())
def test_written_rows_parse_back_to_their_numbers(table):
    times, positions, text = table
    parsed = WaypointTable.parse(text)
    assert parsed.times == tuple(times)
    assert parsed.positions == tuple(tuple(map(float, p)) for p in positions)


def test_a_row_of_any_length_parses():
    """The former FMU parser cut rows at 512 characters; blanks do not count against a row."""
    text = "0" + " " * 2000 + "1 2 3; 5 4 5 6"
    assert WaypointTable.parse(text).positions == ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0))


@pytest.mark.parametrize("text, message", [
    ("", "reference.waypoints = '': needs at least one row 't x y z'"),
    (" ; \n ", "needs at least one row"),
    ("0 0 0", "row 1 = '0 0 0': must be four finite numbers 't x y z'"),
    ("0 0 0 0 0", "row 1 = '0 0 0 0 0': must be four finite numbers"),
    ("0 0 0 0; 1 0 0 inf", "row 2 = '1 0 0 inf': must be four finite numbers"),
    ("0 0 0 nan", "row 1 = '0 0 0 nan': must be four finite numbers"),
    ("0 0 0 x", "row 1 = '0 0 0 x': must be four numbers 't x y z'"),
    ("0 0 0 1x", "row 1 = '0 0 0 1x': must be four numbers"),
    ("5 0 0 0; 5 1 1 1", "row 2 = '5 1 1 1': time 5 s must be after 5 s"),
    ("5 0 0 0; 4 1 1 1", "row 2 = '4 1 1 1': time 4 s must be after 5 s"),
])
def test_a_bad_table_is_refused_naming_the_row(text, message):
    with pytest.raises(ParameterError) as refused:
        WaypointTable.parse(text)
    assert any(message in problem for problem in refused.value.problems), refused.value.problems


def test_every_bad_row_is_named_and_the_good_ones_kept_in_order():
    with pytest.raises(ParameterError) as refused:
        WaypointTable.parse("0 0 0 0; 1 x 0 0; 2 0 0; 3 1 1 1; 2.5 0 0 0")
    assert [p.split(":")[0] for p in refused.value.problems] == [
        "reference.waypoints row 2 = '1 x 0 0'", "reference.waypoints row 3 = '2 0 0'",
        "reference.waypoints row 5 = '2.5 0 0 0'"]


def test_the_reference_holds_each_row_until_the_next():
    table = WaypointTable.parse("0 0 0 0; 5 0.2 -0.2 0.4; 10 0.4 -0.4 0.4")
    expected = {-1.0: (0, 0, 0), 0.0: (0, 0, 0), 4.999: (0, 0, 0), 5.0: (0.2, -0.2, 0.4), 9.0: (0.2, -0.2, 0.4),
                10.0: (0.4, -0.4, 0.4), 1e9: (0.4, -0.4, 0.4)}
    for t, position in expected.items():
        assert tuple(table.at(t)) == position, t
    many = table.at(np.array([[-1.0, 5.0], [9.0, 10.0]]))
    assert many.shape == (2, 2, 3) and tuple(many[1, 1]) == (0.4, -0.4, 0.4)


def test_mpc_fmu_refuses_a_bad_table_with_the_libraries_words(built_fmus):
    """Mpc.fmu runs the same parser: its logged refusal is cosim.reference's ParameterError, line for line."""
    from orchestrator.errors import FmuCallError
    from orchestrator.fmu import Fmu

    text = "0 0 0 0; 1 x 0 0; 0.5 1 1 1"
    with pytest.raises(ParameterError) as refused:
        WaypointTable.parse(text)
    fmu = Fmu(built_fmus["Mpc"])
    instance = fmu.instantiate("mpc")
    instance.set_values({"reference.waypoints": text})
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    with pytest.raises(FmuCallError):
        instance.exit_initialization_mode()
    logged = [m.text for m in instance.messages if m.status == "error"]
    instance.free()
    fmu.cleanup()
    assert all(any(problem in line for line in logged) for problem in refused.value.problems), logged
