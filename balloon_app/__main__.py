"""``python -m balloon_app`` and the ``cosim`` command: signals caught first, then the application loaded."""

import os

from orchestrator.process_exit import ExitAfterCleanup

from orchestrator.interrupts import InterruptFlag, catch_signals  # isort: skip (after the exit function)


def main() -> int:
    """The ``cosim`` entry point: a Ctrl-C while the libraries load is taken like any other (exit 130); the process
    ends without the teardown of its modules once every exit function has run (orchestrator.process_exit)."""
    exit_after_cleanup = ExitAfterCleanup()
    early = InterruptFlag()
    catch_signals(early)
    # The command's arrays are small: numpy's OpenBLAS threads would only spin (a core each after start-up, in
    # every process a campaign starts). A user's own setting is kept.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from balloon_app.cli import main as cosim

    return exit_after_cleanup.returned(cosim(None, early))


if __name__ == "__main__":
    raise SystemExit(main())
