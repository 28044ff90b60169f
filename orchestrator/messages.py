"""What the FMUs logged at warning level or above during a run, grouped for metadata.json and stderr.

Each FMU message (orchestrator.fmu.LogMessage) is stamped with the simulated time at which
it arrived. Messages of one component and status whose texts differ only in their numbers
("t = 3 s: status 2" and "t = 4 s: status 2") are one group: counted, with the first and last
time and the first text verbatim. Messages below warning level (ok, pending) are not kept.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .fmu import LogMessage

#: The FMI statuses whose messages are kept, mildest first.
KEPT_STATUSES = ("warning", "discard", "error", "fatal")
#: A number in a message's text (integer, decimal or exponent form): masked when grouping.
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
#: How many groups the end-of-run summary on stderr shows (metadata.json keeps them all).
SUMMARY_LINES = 5


@dataclass
class MessageGroup:
    """Messages of one component and status that differ only in their numbers."""

    component: str
    status: str
    text: str  # the first message, verbatim
    count: int = 0
    first_time: float = 0.0  # [s] simulated time of the first
    last_time: float = 0.0  # [s] of the last

    def as_data(self) -> dict:
        """The group as metadata.json holds it."""
        return {"component": self.component, "status": self.status, "message": self.text, "count": self.count,
                "first_time": self.first_time, "last_time": self.last_time}



@dataclass
class MessageLog:
    """The run's FMU messages at warning level or above, grouped (the module docstring)."""

    groups: dict[tuple[str, str, str], MessageGroup] = field(default_factory=dict)

    def add(self, message: LogMessage, time: float) -> None:
        """Keep ``message`` (logged at simulated ``time`` [s]) if its status is warning or worse."""
        if message.status not in KEPT_STATUSES:
            return
        key = (message.instance, message.status, NUMBER.sub("#", message.text))
        group = self.groups.get(key)
        if group is None:
            group = self.groups[key] = MessageGroup(message.instance, message.status, message.text, first_time=time)
        group.count += 1
        group.last_time = time

    @property
    def total(self) -> int:
        """How many messages were kept."""
        return sum(g.count for g in self.groups.values())

    def as_data(self) -> list[dict]:
        """Every group, in the order they first appeared (metadata.json's ``fmu_messages``)."""
        return [g.as_data() for g in self.groups.values()]


def summary_lines(groups: list[dict]) -> list[str]:
    """A few lines for stderr at the end of a run from metadata.json's ``fmu_messages`` (MessageLog.as_data):
    empty if nothing was logged, else a count and the worst groups first, each on one line."""
    if not groups:
        return []
    ranked = sorted(groups, key=lambda g: (-KEPT_STATUSES.index(g["status"]), -g["count"]))
    lines = [f"FMU messages: {sum(g['count'] for g in groups)} at warning level or above, in {len(groups)} kind(s)"]
    for g in ranked[:SUMMARY_LINES]:
        span = f"t = {g['first_time']:g} s" if g["count"] == 1 else f"t = {g['first_time']:g} .. {g['last_time']:g} s"
        lines.append(f"  {g['component']}: {g['count']} x {g['status']} ({span}): {g['message']}")
    if len(ranked) > SUMMARY_LINES:
        lines.append(f"  ... {len(ranked) - SUMMARY_LINES} more kind(s) in metadata.json (fmu_messages)")
    return lines
