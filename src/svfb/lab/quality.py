"""Data-quality flags of a study's export: how long each part took, idle time, straight-lining,
presentations that left the schedule, attention checks and repeated platform ids.

Flags describe; they exclude no one. The researcher decides (ahead, in the preregistration)
which flag leaves a participant out of an analysis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise

from svfb.lab.database import ConditionSession, Participant
from svfb.lab.protocol import Condition, Protocol
from svfb.teach.store import OBJECT, OPEN, Event

IDLE_SECONDS = 60.0  # a silence longer than this between two events of a session counts as idle
STRAIGHT_LINE_ITEMS = 3  # fewer items than this say nothing by being all the same


@dataclass(frozen=True)
class SessionQuality:
    """One condition session's flags."""

    duration_minutes: float  # from its first event to its last, wall clock
    idle_minutes: float  # silences over IDLE_SECONDS while a server ran, summed
    longest_silence_minutes: float
    presentations: int
    scheduled: int
    schedule_deviations: int  # presentations other than the scheduled one at their place
    random_presentations: int
    time_limit_reached: bool

    def columns(self) -> dict[str, object]:
        return {
            "duration_minutes": self.duration_minutes,
            "idle_minutes": self.idle_minutes,
            "longest_silence_minutes": self.longest_silence_minutes,
            "presentations": self.presentations,
            "scheduled_presentations": self.scheduled,
            "schedule_deviations": self.schedule_deviations,
            "random_presentations": self.random_presentations,
            "time_limit_reached": self.time_limit_reached,
        }


SESSION_COLUMNS = tuple(SessionQuality(0.0, 0.0, 0.0, 0, 0, 0, 0, False).columns())


def session_quality(
    protocol: Protocol,
    participant: Participant,
    reference: ConditionSession,
    condition: Condition,
    events: Sequence[Event],
) -> SessionQuality:
    times = [e.time for e in events]
    # A gap that ends in an "open" is the server away (a restart), not the participant.
    silences = [
        later.time - earlier.time for earlier, later in pairwise(events) if later.kind != OPEN
    ]
    presented = [e.payload for e in events if e.kind == OBJECT]
    schedule = protocol.schedule(condition, participant.presentation_order)
    deviations = sum(
        1 for i, p in enumerate(presented) if i >= len(schedule) or p["object"] != schedule[i]
    )
    end = reference.finished if reference.finished is not None else (times[-1] if times else 0.0)
    reached = condition.time_limit is not None and end - reference.started >= 60.0 * (
        condition.time_limit
    )
    return SessionQuality(
        duration_minutes=(times[-1] - times[0]) / 60.0 if times else 0.0,
        idle_minutes=sum(s for s in silences if s > IDLE_SECONDS) / 60.0,
        longest_silence_minutes=max(silences, default=0.0) / 60.0,
        presentations=len(presented),
        scheduled=len(schedule),
        schedule_deviations=deviations,
        random_presentations=sum(bool(p.get("random")) for p in presented),
        time_limit_reached=reached,
    )


def straight_lined(answers: Mapping[str, int]) -> bool:
    """Every item of a questionnaire given the same answer (with enough items to mean it)."""
    return len(answers) >= STRAIGHT_LINE_ITEMS and len(set(answers.values())) == 1


def repeated_platform_ids(participants: Sequence[Participant]) -> set[str]:
    """Platform ids enrolled more than once (a person joining twice, or a shared id)."""
    seen: dict[str, int] = {}
    for p in participants:
        if p.platform_id:
            seen[p.platform_id] = seen.get(p.platform_id, 0) + 1
    return {pid for pid, n in seen.items() if n > 1}
