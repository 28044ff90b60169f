"""Every `cosim` command line README.md shows runs as written, except those that need hardware or never end.

A command line is a line of a fenced code block that starts with ``cosim``, or an inline code span
``cosim SUBCOMMAND ARG...``; one with a placeholder (an upper-case word such as DIR or SCENARIO, ``...``,
``[``, ``|``) is a synopsis, not a command line. Each runs, in README order, from a scratch folder that
sees the checkout's ``balloon_app/`` (the paths the README uses), with the build folder in that scratch
folder (``cosim build`` first, as the Quickstart's ``make demo`` does), and must exit 0 (or the code its
README comment states, '# ... exit 3') with nothing on stderr that looks like a traceback.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
PLACEHOLDER = re.compile(r"\b[A-Z][A-Z0-9_]*\b|\.\.\.|\[|\||<")
#: Commands that are whole command lines without arguments (elsewhere ``cosim run`` alone names a command).
WITHOUT_ARGUMENTS = ("cosim build", "cosim scenarios", "cosim robot-emulator")
#: Command lines not run here, and why (each must still be in the README: checked).
NOT_RUN = {
    "cosim robot-emulator": "a server: it serves a pty until stopped (tests/test_emulator.py runs it)",
}
#: The build every other command needs (the Quickstart's `make demo` runs it first): run first.
FIRST = "cosim build"


def readme_command_lines(text: str) -> list[str]:
    """The README's `cosim` command lines, whitespace normalised, in order, once each (the module docstring)."""
    return list(expected_exit_codes(text))


def expected_exit_codes(text: str) -> dict[str, int]:
    """Each command line (``readme_command_lines``) and the exit code its README comment states ('# ... exit 3'),
    0 where it states none."""
    found, codes, in_block = [], {}, False
    for line in text.splitlines():
        if line.strip().startswith("```"):
            in_block = not in_block
        elif in_block and line.strip().startswith("cosim "):
            command, _, comment = line.partition("  #")
            found.append(command)
            stated = re.search(r"\bexit (\d+)", comment)
            if stated:
                codes[" ".join(command.split())] = int(stated.group(1))
    found += re.findall(r"`(cosim [^`]+)`", text)
    lines = [" ".join(line.split()) for line in found]
    return {line: codes.get(line, 0) for line in dict.fromkeys(lines)
            if (len(line.split()) > 2 or line in WITHOUT_ARGUMENTS) and not PLACEHOLDER.search(line)}


def test_the_readme_lists_what_this_test_runs():
    lines = readme_command_lines(README.read_text())
    assert "cosim build" in lines and all(line in lines for line in NOT_RUN)
    assert any(line.startswith("cosim run paper_closed_loop --out") for line in lines)
    assert any(line.startswith("cosim campaign ") for line in lines)


def test_every_readme_command_line_runs_as_written(tmp_path):
    expected = expected_exit_codes(README.read_text())
    lines = sorted((line for line in expected if line not in NOT_RUN), key=lambda line: line != FIRST)
    (tmp_path / "balloon_app").symlink_to(REPO / "balloon_app")
    env = {**os.environ, "COSIM_BUILD_DIR": str(tmp_path / "build"), "MPLBACKEND": "Agg"}
    cosim = [sys.executable, "-m", "balloon_app"]
    for line in lines:
        completed = subprocess.run(cosim + shlex.split(line)[1:], cwd=tmp_path, env=env, capture_output=True, text=True,
                                   timeout=900)
        assert completed.returncode == expected[line], f"{line}\nexit {completed.returncode}\n{completed.stderr[-3000:]}"
        assert "Traceback" not in completed.stderr, f"{line}\n{completed.stderr[-3000:]}"


@pytest.mark.parametrize("text, expected", [
    ("```\ncosim run x --out y  # a comment\n```", ["cosim run x --out y"]),
    ("```\ncosim run x --out z  # degraded: exit 3\n```", ["cosim run x --out z"]),
    ("see `cosim run SCENARIO --out DIR` and `cosim plot\n  out/a`", ["cosim plot out/a"]),
    ("`cosim run` and `cosim build`", ["cosim build"]),
])
def test_command_lines_are_found_and_synopses_left_out(text, expected):
    assert readme_command_lines(text) == expected


def test_a_stated_exit_code_is_read_from_the_comment():
    assert expected_exit_codes("```\ncosim run a --out b  # twice the gusts: exit 3\ncosim run c --out d\n```") == {
        "cosim run a --out b": 3, "cosim run c --out d": 0}
