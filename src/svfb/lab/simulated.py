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
from svfb.lab.database import AT_END, AT_START, PRACTICE, ConditionSession, StudyDatabase
from svfb.lab.questionnaires import (
    Form,
    LikertScale,
    NasaTlx,
    Questionnaire,
    SystemUsabilityScale,
)
from svfb.learners import LEARNERS
from svfb.session import Phase
from svfb.signals.posing_teacher import PosingTeacher
from svfb.teach import modes
from svfb.teach.live import CommandError
from svfb.teach.modes.camera import CameraSession
from svfb.teach.store import OPEN, Event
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
        answer_due(database, participant.id, rng)
        positions = [PRACTICE] if database.protocol.practice is not None else []
        for position in [*positions, *range(len(participant.conditions))]:
            reference = database.start_condition(participant.id, position)
            teach_condition(database, participant.id, reference, gestures, rng, behaviour)
            database.finish_condition(participant.id, position)
            answer_due(database, participant.id, rng)
            if progress is not None and position != PRACTICE:
                progress(1)
        database.complete(participant.id)
    return ids


def answer_due(database: StudyDatabase, participant: str, rng: np.random.Generator) -> None:
    """Answer every questionnaire and form due now, as the participant's page asks them."""
    protocol = database.protocol
    while (due := database.due(database.participant(participant))) is not None:
        questionnaire, condition = due
        form = protocol.forms.get(questionnaire)
        if form is not None:
            answers: dict[str, object] = dict(simulated_form_answers(form, rng))
        else:
            guided = (
                condition in (AT_START, AT_END)
                or LEARNERS[protocol.condition(condition).learner].uses_guidance
            )
            answers = dict(simulated_answers(protocol.questionnaires[questionnaire], rng, guided))
        database.record_answers(participant, questionnaire, answers, condition)


def teach_condition(
    database: StudyDatabase,
    participant: str,
    reference: ConditionSession,
    gesture_of_action: np.ndarray,
    rng: np.random.Generator,
    behaviour: SimulatedParticipant,
) -> None:
    """Teach one console session through :class:`LiveSession`, as the console's page would."""
    store = database.store
    session = reference.session
    store.append(session, OPEN, {"resumed": False})
    live = modes.rebuilt(store, session, store.events(session))
    task = live.task
    intended = plan_intended_actions(task)
    record = database.participant(participant)
    condition = database.condition(reference)
    schedule = database.protocol.schedule(condition, record.presentation_order)
    uses_guidance = live.run.learner.uses_guidance
    raw = live.settings.signals != "palette"
    n_gestures = database.protocol.gestures
    camera = live if isinstance(live, CameraSession) else None
    # Before the camera, the participant makes one hand pose of their own for each action.
    poser = PosingTeacher(task.n_actions, rng) if camera is not None and uses_guidance else None
    clock = 0.0  # the camera page's clock: seconds since it loaded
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
                        gesture = wrong_gesture(
                            rng, gesture_of_action, task.n_actions, n_gestures, raw
                        )
            if poser is not None and camera is not None and gesture is not None:
                meant = int(np.flatnonzero(gesture_of_action == gesture)[0])
                event = show_pose(camera, poser, meant)
            else:
                event = live.act(gesture)  # in a stroke session, the gesture's stamp drawn
            right = event.payload["action"] == intended[state]
            if rng.random() < behaviour.wrong_feedback:
                right = not right
            if camera is not None:  # a nod or shake, recognised half a second after it began
                clock += 2.0
                camera.head_gesture(1 if right else -1, clock, clock + 0.5)
            else:
                live.give_feedback(1 if right else -1)


FULL = "the most a session holds"
"""Words of the console's refusal of a signal once the grounding has all its gestures."""


def show_pose(camera: CameraSession, poser: PosingTeacher, action: int) -> Event:
    """Hold up the hand pose meaning ``action``; when the robot has found all the gestures a
    session holds and reads this pose as a new one, the console refuses it (nothing is
    stored) and the participant lets the robot act unguided, as its page suggests."""
    pose, _ = poser.draw_for(action)
    try:
        return camera.guide_pose(pose.to_json()["hands"])
    except CommandError as refused:
        if FULL not in str(refused):
            raise
        return camera.act(None)


def wrong_gesture(
    rng: np.random.Generator,
    gesture_of_action: np.ndarray,
    n_actions: int,
    n_gestures: int,
    raw: bool,
) -> int:
    """A slip of guidance: any gesture of the palette; in a drawn or camera condition, the
    shape or pose the participant makes for another action (a person makes the signals they
    use, and such a session holds only so many gestures)."""
    if raw:
        return int(gesture_of_action[int(rng.integers(n_actions))])
    return int(rng.integers(n_gestures))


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


def simulated_form_answers(form: Form, rng: np.random.Generator) -> dict[str, object]:
    """Answers a reader would give: a number in range, one of the options (the expected one
    for an attention check), a short text; optional items are sometimes left out."""
    answers: dict[str, object] = {}
    for item in form.items:
        if not item.required and rng.random() < 0.3:
            continue
        if item.kind == "number":
            low = item.low if item.low is not None else 0
            high = item.high if item.high is not None else low + 100
            answers[item.id] = int(rng.integers(low, high + 1))
        elif item.kind == "choice":
            answers[item.id] = item.expect or str(
                item.options[int(rng.integers(len(item.options)))]
            )
        else:
            answers[item.id] = "no comment"
    return answers
