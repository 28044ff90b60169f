"""``python -m orchestrator``: the engine's command line alone, signals caught before the heavy imports."""

from orchestrator.interrupts import InterruptFlag, catch_signals

if __name__ == "__main__":
    early = InterruptFlag()
    catch_signals(early)  # a Ctrl-C while numpy and fmpy load is then taken like any other
    from orchestrator.cli import main

    raise SystemExit(main(None, interrupt=early))
