"""Simulated participants that fill a study database through the lab's and the console's own APIs.

Each participant consents, teaches each of their conditions as a console session (the
objects in their presentation order, feedback on every step, guidance when the robot
recalls no signal or the wrong one, with a few slips), and answers the questionnaires.
It exercises export, analysis and withdrawal on real rows; it is not a server test.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from svfb.errors import ConfigError
from svfb.lab.database import StudyDatabase
from svfb.lab.questionnaires import LikertScale, NasaTlx, Questionnaire, SystemUsabilityScale
from svfb.learners import LEARNERS
from svfb.session import Phase
from svfb.teach.live import LiveSession
from svfb.teach.store import OPEN
from svfb.teacher import plan_intended_actions


@dataclass(frozen=True)
class SimulatedParticipant:
    """How a simulated participant slips: each a probability per signal."""

    wrong_feedback: float = 0.02
    """A nod for a wrong action, or a shake for a right one."""
    missing_guidance: float = 0.05
    """A state due for guidance is left unguided."""
    wrong_guidance: float = 0.02
    """The gesture shown is the one meant for another action."""

    def validate(self) -> None:
        for name in ("wrong_feedback", "missing_guidance", "wrong_guidance"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"{name} must be a probability in [0, 1], got {value}")


def fill_study(
    database: StudyDatabase,
    participants: int,
    seed: int = 0,
    behaviour: SimulatedParticipant | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[str]:
    """Enroll ``participants`` simulated participants and take each through the whole study.

    Returns their ids. ``progress`` is called with 1 after each condition taught.
    """
    behaviour = SimulatedParticipant() if behaviour is None else behaviour
    behaviour.validate()
    ids = []
    for number in range(participants):
        rng = np.random.default_rng(np.random.SeedSequence([seed, number, 0x1AB]))
        enrollment = database.enroll(f"sim-{seed}-{number:03d}")
        ids.append(enrollment.participant)
        database.record_consent(enrollment.participant, True)
        participant = database.participant(enrollment.participant)
        gestures = rng.permutation(database.protocol.gestures)
        for position, condition_id in enumerate(participant.conditions):
            reference = database.start_condition(participant.id, position)
            teach_condition(database, participant.id, reference.session, gestures, rng, behaviour)
            database.finish_condition(participant.id, position)
            for questionnaire in database.protocol.after_each_condition:
                q = database.protocol.questionnaires[questionnaire]
                learner = LEARNERS[database.protocol.condition(condition_id).learner]
                database.record_answers(
                    participant.id,
                    questionnaire,
                    simulated_answers(q, rng, learner.uses_guidance),
                    condition_id,
                )
            if progress is not None:
                progress(1)
        for questionnaire in database.protocol.at_end:
            q = database.protocol.questionnaires[questionnaire]
            database.record_answers(participant.id, questionnaire, simulated_answers(q, rng, True))
        database.complete(participant.id)
    return ids


def teach_condition(
    database: StudyDatabase,
    participant: str,
    session: int,
    gesture_of_action: np.ndarray,
    rng: np.random.Generator,
    behaviour: SimulatedParticipant,
) -> None:
    """Teach one console session through :class:`LiveSession`, as the console's page would."""
    store = database.store
    store.append(session, OPEN, {"resumed": False})
    live = LiveSession(store, session, store.events(session))
    task = live.task
    intended = plan_intended_actions(task)
    record = database.participant(participant)
    condition = database.protocol.condition(record.conditions[record.position])
    schedule = database.protocol.schedule(condition, record.presentation_order)
    uses_guidance = live.run.learner.uses_guidance
    n_gestures = database.protocol.gestures
    for obj in schedule:
        live.place_object(obj)
        while live.phase is not Phase.OBJECT:
            state = live.run.state
            wanted = int(gesture_of_action[int(intended[state])])
            gesture = None
            if uses_guidance and live.run.recalled_signal() != wanted:
                if rng.random() >= behaviour.missing_guidance:
                    gesture = wanted
                    if rng.random() < behaviour.wrong_guidance:
                        gesture = int(rng.integers(n_gestures))
            event = live.act(gesture)
            right = event.payload["action"] == intended[state]
            if rng.random() < behaviour.wrong_feedback:
                right = not right
            live.give_feedback(1 if right else -1)


def simulated_answers(
    questionnaire: Questionnaire, rng: np.random.Generator, guided: bool
) -> dict[str, int]:
    """Plausible answers: a little less workload and a little more agreement when guided."""
    answers: dict[str, int] = {}
    for number, item in enumerate(questionnaire.items, start=1):
        if isinstance(questionnaire, NasaTlx):
            centre = 40 if guided else 55
            value = rng.normal(centre, 15)
        elif isinstance(questionnaire, SystemUsabilityScale):
            value = rng.normal(4 if number % 2 else 2, 0.8)
        elif isinstance(questionnaire, LikertScale):
            high = questionnaire.points
            lean = 0.7 if guided else 0.5
            if item.reverse:
                lean = 1 - lean
            value = rng.normal(1 + lean * (high - 1), 1.0)
        else:
            value = rng.uniform(questionnaire.low, questionnaire.high)
        answers[item.id] = int(np.clip(round(value), questionnaire.low, questionnaire.high))
    return answers
