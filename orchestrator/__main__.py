"""``python -m orchestrator``: the engine's command line alone, signals caught before the heavy imports."""

from orchestrator.process_exit import ExitAfterCleanup

from orchestrator.interrupts import InterruptFlag, catch_signals  # isort: skip (after the exit function)

if __name__ == "__main__":
    exit_after_cleanup = ExitAfterCleanup()  # the last exit function (orchestrator.process_exit)
    early = InterruptFlag()
    catch_signals(early)  # a Ctrl-C while numpy and fmpy load is then taken like any other
    from orchestrator.cli import main

    raise SystemExit(exit_after_cleanup.returned(main(None, interrupt=early)))
