"""Interrupts (SIGINT, SIGTERM) taken as a flag that the loops check between steps.

Python's default SIGINT handler raises KeyboardInterrupt wherever the main
thread happens to be: inside a pythonfmu call into the same interpreter that
exception crosses the FMI boundary as fmi2Fatal, and freeing the instance
afterwards crashes the process. So while a command runs, a signal only sets
a flag (``InterruptFlag.requested``); the master loop, the campaign's wait and
the validation's replays call ``raise_if_requested()`` between steps, which
raises ``Interrupted``. A second signal while the first is pending means
"stop now": the callbacks registered with ``on_force`` run (they write what
must not be lost) and the process exits at once with the signal's code.

Exit codes follow the shell's convention, 128 + signal number: 130 for
SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

from .errors import OrchestratorError

HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def exit_code(signum: int) -> int:
    """The process exit code for a run stopped by ``signum`` (128 + its number)."""
    return 128 + int(signum)


class Interrupted(OrchestratorError):
    """The user interrupted the command (``signum``: the signal); results so far are kept."""

    def __init__(self, signum: int, detail: str = ""):
        self.signum = int(signum)
        self.exit_code = exit_code(signum)
        name = signal.Signals(self.signum).name
        super().__init__(f"interrupted by {name}{' ' + detail if detail else ''}")


class InterruptFlag:
    """The pending signal, if any, of one command; see the module docstring."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._force: list[Callable[[int], None]] = []

    @property
    def requested(self) -> bool:
        """True once a handled signal has arrived."""
        return self.signum is not None

    def raise_if_requested(self, detail: str = "") -> None:
        """Raise Interrupted if a signal is pending."""
        if self.signum is not None:
            raise Interrupted(self.signum, detail)

    def request(self, signum: int, reason: str) -> None:
        """Stop as if ``signum`` had arrived (a Stop button): recorded once, never a forced exit."""
        if self.signum is None:
            self.signum = signum
            print(f"{reason}: stopping after the current step", file=sys.stderr, flush=True)

    def on_force(self, callback: Callable[[int], None]) -> Callable[[], None]:
        """Run ``callback(signum)`` if a second signal forces an immediate exit; returns the unregistration."""
        self._force.append(callback)
        return lambda: self._force.remove(callback) if callback in self._force else None

    def handle(self, signum: int, _frame: FrameType | None) -> None:
        """The signal handler: the first signal is recorded, a second one exits at once."""
        if self.signum is None:
            self.signum = signum
            print(f"{signal.Signals(signum).name}: stopping after the current step "
                  "(send it again to stop at once)", file=sys.stderr, flush=True)
            return
        for callback in list(self._force):
            try:
                callback(signum)
            except Exception as error:  # noqa: BLE001 - exiting anyway; say what could not be saved
                print(f"while stopping: {type(error).__name__}: {error}", file=sys.stderr, flush=True)
        print(f"{signal.Signals(signum).name} again: stopped at once", file=sys.stderr, flush=True)
        os._exit(exit_code(self.signum))


def catch_signals(flag: InterruptFlag) -> dict[int, object]:
    """Install ``flag``'s handlers for SIGINT and SIGTERM (not for one the process ignores); the previous ones."""
    previous = {}
    for signum in HANDLED_SIGNALS:
        if signal.getsignal(signum) is signal.SIG_IGN:
            continue  # started ignoring it (nohup, a background job): keep ignoring it
        try:
            previous[signum] = signal.signal(signum, flag.handle)
        except ValueError:  # not the main thread: signals cannot be handled here
            break
    return previous


@contextmanager
def deferred_interrupts(flag: InterruptFlag | None = None) -> Iterator[InterruptFlag]:
    """Install the flag-setting handlers for SIGINT and SIGTERM; restore the previous ones after.

    ``flag``: one whose handlers an entry point installed before its imports (a signal during start-up
    is then pending in it, and taken like any other).
    """
    flag = flag if flag is not None else InterruptFlag()
    previous = catch_signals(flag)
    try:
        yield flag
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
