"""Whether a run that finished did its task: the application's judge, called by the engine.

A co-simulation can reach its stop time while the system failed at what it was for (a
controller that gave up, a quantity far from its target). The engine cannot tell:
it knows no model. An application registers a ``Judge`` (ModelLibrary.judge); after every
run that reaches its stop time the engine gives it the run (``FinishedRun``: its folder with
results.csv, its metadata, the scenario's ``[task]`` criteria and the recorded columns) and takes back a Verdict.
A degraded verdict makes the run's status "degraded" (metadata.json holds the reasons;
``cosim run`` exits with DEGRADED_EXIT and prints them in one line). A judge that finds
nothing to judge (no criteria, no columns it knows) returns a clean verdict.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Exit code of a run (or campaign) that finished with a degraded verdict (0 clean, 1 failed, 2 user error).
DEGRADED_EXIT = 3


@dataclass(frozen=True)
class FinishedRun:
    """What a judge is given: the results folder, metadata.json's content so far, the [task] criteria, and the
    recorded columns if the recorder kept them (``results()`` gives them either way)."""

    folder: Path
    metadata: Mapping[str, Any]
    task: Mapping[str, Any]
    recorded: Mapping[str, Any] | None = None

    def results(self) -> Mapping[str, Any]:
        """results.csv as {column: numpy array}: the recorder's copy, else read from the folder."""
        from .results import recorded_or_read

        return recorded_or_read(self.recorded, self.folder)


@dataclass(frozen=True)
class Verdict:
    """A judge's finding: the reasons the run is degraded (none: it did its task), what was measured, and
    what could not be judged (``unjudged``: a criterion whose data the run did not record or reach)."""

    reasons: tuple[str, ...] = ()
    measured: Mapping[str, Any] = field(default_factory=dict)
    unjudged: tuple[str, ...] = ()

    @property
    def degraded(self) -> bool:
        """Whether any reason was found."""
        return bool(self.reasons)

    @property
    def reason(self) -> str:
        """The reasons in one line ('' if none)."""
        return "; ".join(self.reasons)

    def as_data(self) -> dict:
        """The verdict as metadata.json holds it."""
        return {"status": "degraded" if self.degraded else "clean", "reasons": list(self.reasons),
                "measured": dict(self.measured), "unjudged": list(self.unjudged)}


Judge = Callable[[FinishedRun], Verdict]


def no_judge(run: FinishedRun) -> Verdict:
    """The engine's own judge: it knows no task, so a scenario's criteria are reported as not judged."""
    return Verdict(unjudged=tuple(f"task.{name}: no application judges it" for name in run.task))
