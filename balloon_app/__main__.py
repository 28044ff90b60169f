"""``python -m balloon_app`` and the ``cosim`` command: signals caught first, then the application loaded."""

from orchestrator.interrupts import InterruptFlag, catch_signals


def main() -> int:
    """The ``cosim`` entry point: a Ctrl-C while the libraries load is taken like any other (exit 130)."""
    early = InterruptFlag()
    catch_signals(early)
    from balloon_app.cli import main as cosim

    return cosim(None, early)


if __name__ == "__main__":
    raise SystemExit(main())
