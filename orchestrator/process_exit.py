"""Ending a command's process without the interpreter's teardown of its modules.

When a command returns, Python joins its threads, runs the exit functions (atexit: logging's flush, temporary
folders, multiprocessing's children), then frees every object of every module. That last part took 40-50 ms after
a 0.5 s run (numpy's, fmpy's and the engine's objects), a tenth of its wall time, and does nothing a user sees:
the commands close (and results.csv fsyncs) every file they write before they return.

Call order: ``exit_after_cleanup = ExitAfterCleanup()`` before anything else registers an exit function (the
entry point's first lines: exit functions run last-registered first, so this one runs after all the others);
``exit_after_cleanup.returned(code)`` with the command's exit code as it returns. At exit, once every other exit
function has run, it flushes stdout and stderr and ends the process with that code. A command that did not
return (an exception, argparse's ``--help``) ends the usual way.
"""

from __future__ import annotations

import atexit
import os
import sys


class ExitAfterCleanup:
    """The last exit function: the process ends with the command's code, its modules not torn down."""

    def __init__(self) -> None:
        self.code: int | None = None
        atexit.register(self._end)

    def returned(self, code: int) -> int:
        """Record the command's exit code (returned, for ``raise SystemExit(...)``)."""
        self.code = code
        return code

    def _end(self) -> None:
        if self.code is None:
            return
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # a closed or broken pipe: nothing more can reach it
                pass
        os._exit(self.code)
