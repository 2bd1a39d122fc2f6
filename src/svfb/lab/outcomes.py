"""What each participant's condition session achieved, replayed from the console's log.

Every session is rebuilt with :func:`svfb.teach.replay.replay` (which checks each logged
action against the learner) and measured with the simulation's own metrics code.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from svfb.lab.database import ConditionSession, Participant, StudyDatabase
from svfb.lab.protocol import Condition
from svfb.metrics import RunMetrics, run_metrics
from svfb.record import StepRecord
from svfb.studies.paper import table_one
from svfb.tasks.finite import FiniteTask
from svfb.teach.replay import (
    LoggedStep,
    q_values_learned,
    replay,
    step_record,
    training_minutes,
)
from svfb.teach.store import OPEN, Event
from svfb.teacher import plan_intended_actions


@dataclass(frozen=True)
class TaughtCondition:
    """One participant x condition: the steps taught, their record and metrics."""

    participant: Participant
    reference: ConditionSession
    condition: Condition
    task: FiniteTask
    steps: list[LoggedStep]
    record: StepRecord
    metrics: RunMetrics
    table: dict[str, float]  # Table I's rows, plus training_time_minutes
    minutes_at_step: np.ndarray  # teaching minutes elapsed at each step's feedback
    trial_starts: tuple[int, ...] = ()  # each trial's named start (object), -1 for a drawn one

    @property
    def finished(self) -> bool:
        return self.reference.finished is not None


def taught_conditions(
    database: StudyDatabase, progress: Callable[[int, int], None] | None = None
) -> list[TaughtCondition]:
    """Every condition session of every participant, in participant then position order.

    ``progress(done, total)`` is called after each session is replayed.
    """
    participants = {p.id: p for p in database.participants()}
    references = database.condition_sessions()
    result = []
    for done, reference in enumerate(references, start=1):
        events = database.store.events(reference.session)
        result.append(measure(participants[reference.participant], reference, database, events))
        if progress is not None:
            progress(done, len(references))
    return result


def measure(
    participant: Participant,
    reference: ConditionSession,
    database: StudyDatabase,
    events: list[Event],
) -> TaughtCondition:
    rebuilt = replay(events)
    task = rebuilt.run.task
    record = step_record(
        rebuilt.steps, task, plan_intended_actions(task), q_values_learned(rebuilt.run)
    )
    metrics = run_metrics(record, task.undesired)
    table = table_one(metrics)
    table["training_time_minutes"] = training_minutes(events)
    table["teaching_signals"] = table["feedback"] + table["guidance"]
    return TaughtCondition(
        participant=participant,
        reference=reference,
        condition=database.protocol.condition(reference.condition),
        task=task,
        steps=rebuilt.steps,
        record=record,
        metrics=metrics,
        table=table,
        minutes_at_step=minutes_at_steps(events, rebuilt.steps),
        trial_starts=tuple(rebuilt.trial_objects),
    )


def minutes_at_steps(events: list[Event], steps: list[LoggedStep]) -> np.ndarray:
    """Teaching minutes elapsed when each step's feedback came, gaps without a server left out.

    The same clock as :func:`svfb.teach.replay.training_minutes`.
    """
    times = np.array([e.time for e in events])
    gaps = np.diff(times, prepend=times[:1] if len(times) else times)
    gaps[[i for i, e in enumerate(events) if e.kind == OPEN]] = 0.0
    elapsed = np.cumsum(np.maximum(gaps, 0.0)) / 60.0
    feedback_times = np.array([s.feedback_at for s in steps])
    index = np.searchsorted(times, feedback_times, side="right") - 1
    return elapsed[index] if len(steps) else np.zeros(0)
