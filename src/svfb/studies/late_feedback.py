"""Late-feedback study: a teacher whose nods land after the robot has acted again.

The paper credits feedback to the action just taken. A person's nod can come a step or
more late, and then lands on a later action (the next trial's first included). This
study measures SVFB, FB and TAMER with the paper's rule (``feedback_credit="none"``) and
with the delay worked out from the feedback (``"auto"``, :mod:`svfb.learners.credit`),
with the delay given three ways:

- in steps, as the simulated teacher's ``late_feedback``;
- in seconds under the teacher time model fitted to Table I (:mod:`svfb.teacher_time`):
  a nod ``x`` seconds after an action lands ``floor(x / seconds_per_step)`` steps later
  (guided steps take longer, so on them a nod lands at most that late);
- in seconds in the console's timed pace (``svfb teach --pace timed``): the robot waits
  a feedback window after acting and a guidance window before its next action, and a nod
  that comes while the robot waits for guidance is refused. Where each nod lands is
  worked out event by event (:func:`timed_pace_landings`); the engine's teacher then has
  the most common delay, and the other nods count as missing.

Convergence is the strict reading: every action of every later trial intended.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Mapping
from dataclasses import dataclass

from svfb.engine import Experiment
from svfb.learners import make_learner
from svfb.studies.base import (
    Cell,
    CellStudy,
    ConvergenceSummary,
    Measured,
    StudySettings,
    finite_or_none,
    summarise_convergence,
)
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import MAX_FEEDBACK_DELAY, TeacherConfig
from svfb.teacher_time import PAPER_TIME_MODEL

LEARNERS = ("svfb", "fb", "tamer")
CREDITS = ("none", "auto")
STEP_DELAYS = (0, 1, 2, 3, 4)
"""Delays in steps."""
MODEL_SECONDS = (0.0, 5.0, 10.0, 20.0, 30.0)
"""Delays in seconds under the teacher time model."""
PACE_SECONDS = (0.0, 2.0, 5.0, 10.0, 18.0)
"""Delays in seconds in the console's timed pace."""
GUIDANCE_WINDOW = 4.0
"""Seconds the robot waits for guidance in the timed pace (``svfb teach``'s default)."""
FEEDBACK_WINDOW = 4.0
"""Seconds the robot waits for feedback in the timed pace (``svfb teach``'s default)."""
ERRING = 0.1
"""Wrong-feedback rate of the on-time teacher who errs (is ``"auto"`` within noise of ``"none"``?)."""


def steps_late_under_time_model(seconds: float, seconds_per_step: float) -> int:
    """How many steps later a nod ``seconds`` after an action lands, one step taking ``seconds_per_step``."""
    return int(math.floor(seconds / seconds_per_step + 1e-9))


def timed_pace_landings(
    seconds: float, guidance_window: float, feedback_window: float, n_actions: int = 400
) -> Counter[int]:
    """Where the nods land in the timed pace when each comes ``seconds`` after its action.

    The teacher gives no guidance, so the robot waits each window out; a nod that comes
    within a feedback window is that window's feedback (and closes it at once); one that
    comes while the robot waits for guidance is refused. Returns how many of the
    ``n_actions`` nods landed ``k`` actions late (key ``k``) or were refused (key -1).
    """
    if not seconds >= 0.0:
        raise ValueError(f"a delay must be non-negative seconds, got {seconds}")
    waiting: deque[tuple[float, int]] = deque()  # nods on their way: (arrival, action)
    landed: Counter[int] = Counter()
    now = 0.0
    for action in range(n_actions):
        waiting.append((now + seconds, action))  # the robot acts at ``now``
        while waiting and waiting[0][0] < now:  # came while it waited for guidance
            waiting.popleft()
            landed[-1] += 1
        closes = now + feedback_window
        if waiting and waiting[0][0] < closes:
            arrival, about = waiting.popleft()
            landed[action - about] += 1
            closes = arrival
        now = closes + guidance_window
    if waiting:  # still on their way when the session ends
        landed[-1] += len(waiting)
    return landed


@dataclass(frozen=True)
class Delay:
    """One way the teacher is late, and the simulated teacher it comes to."""

    unit: str  # "steps", "seconds (time model)", "seconds (timed pace)", "on time, erring"
    value: float
    late_steps: int
    missing: float  # share of the nods that never land
    landings: dict[int, float]  # share of nods by steps late (-1: refused); steps: {late: 1}

    def teacher(self) -> TeacherConfig:
        wrong = ERRING if self.unit == "on time, erring" else 0.0
        return TeacherConfig(
            late_feedback=self.late_steps, missing_feedback=self.missing, wrong_feedback=wrong
        )

    def to_json(self) -> dict[str, object]:
        return {
            "unit": self.unit,
            "value": self.value,
            "late_steps": self.late_steps,
            "missing": self.missing,
            "landings": {str(k): v for k, v in sorted(self.landings.items())},
        }


def delays() -> list[Delay]:
    """Every delay the study measures, in its order."""
    out = [Delay("steps", d, d, 0.0, {d: 1.0}) for d in STEP_DELAYS]
    per_step = PAPER_TIME_MODEL.seconds_per_step
    for seconds in MODEL_SECONDS:
        k = min(steps_late_under_time_model(seconds, per_step), MAX_FEEDBACK_DELAY)
        out.append(Delay("seconds (time model)", seconds, k, 0.0, {k: 1.0}))
    for seconds in PACE_SECONDS:
        landed = timed_pace_landings(seconds, GUIDANCE_WINDOW, FEEDBACK_WINDOW)
        total = sum(landed.values())
        shares = {k: n / total for k, n in landed.items()}
        on_their_way = [k for k in shares if k >= 0]
        k = max(on_their_way, key=lambda j: (shares[j], -j)) if on_their_way else 0
        k = min(k, MAX_FEEDBACK_DELAY)
        missing = 1.0 - (shares.get(k, 0.0) if on_their_way else 0.0)
        out.append(Delay("seconds (timed pace)", seconds, k, round(missing, 6), shares))
    out.append(Delay("on time, erring", 0, 0, 0.0, {0: 1.0}))
    return out


@dataclass(frozen=True)
class LateRow:
    """One learner with one credit rule under one delay."""

    delay: Delay
    learner: str
    credit: str
    summary: ConvergenceSummary

    def to_json(self) -> dict[str, object]:
        return {
            "delay": self.delay.to_json(),
            "learner": self.learner,
            "credit": self.credit,
            **self.summary.to_json(),
        }


@dataclass(frozen=True)
class LateFeedbackResult:
    settings: StudySettings
    rows: list[LateRow]
    targets: dict[str, object]

    def row(self, unit: str, value: float, learner: str, credit: str) -> LateRow:
        for r in self.rows:
            if (r.delay.unit, r.delay.value, r.learner, r.credit) == (unit, value, learner, credit):
                return r
        raise KeyError((unit, value, learner, credit))

    def to_json(self) -> dict[str, object]:
        return {
            "rows": [r.to_json() for r in self.rows],
            "targets": self.targets,
            "time_model": {
                "seconds_per_step": PAPER_TIME_MODEL.seconds_per_step,
                "seconds_per_guidance": PAPER_TIME_MODEL.seconds_per_guidance,
            },
            "timed_pace": {"guidance_window": GUIDANCE_WINDOW, "feedback_window": FEEDBACK_WINDOW},
            "convergence": "every-action-intended",
            "settings": self.settings.to_json(),
        }


class LateFeedbackStudy(CellStudy[LateFeedbackResult]):
    name = "late-feedback"
    renderer = "svfb.report.studies:LATE_FEEDBACK"
    summary = (
        "feedback landing late, in steps and in seconds: svfb, fb and tamer with the paper's"
        " credit rule and with the delay worked out from the feedback"
    )

    def cells(self) -> list[Cell]:
        task = make_sorting_task()
        return [
            Cell(
                (delay.unit, delay.value, learner, credit),
                Experiment(
                    task,
                    make_learner(learner, feedback_credit=credit),
                    delay.teacher(),
                    n_trials=self.config.trials,
                ),
            )
            for delay in delays()
            for learner in LEARNERS
            for credit in CREDITS
        ]

    def analyse(self, measured: Mapping[tuple[object, ...], Measured]) -> LateFeedbackResult:
        seed = self.config.seed
        summarise_convergence(measured.values(), seed)
        rows = [
            LateRow(
                delay,
                learner,
                credit,
                measured[(delay.unit, delay.value, learner, credit)].convergence(seed),
            )
            for delay in delays()
            for learner in LEARNERS
            for credit in CREDITS
        ]
        return LateFeedbackResult(self.config, rows, _targets(measured, self.config.runs, seed))


def _targets(
    measured: Mapping[tuple[object, ...], Measured], runs: int, seed: int
) -> dict[str, object]:
    """SVFB with ``"auto"``: converged runs one and two steps late; on time, against ``"none"``."""

    def converged(delay: int) -> int:
        return int(measured[("steps", delay, "svfb", "auto")].metrics.converged.sum())

    on_time = {c: measured[("steps", 0, "svfb", c)] for c in CREDITS}
    erring = {c: measured[("on time, erring", 0, "svfb", c)].convergence(seed) for c in CREDITS}
    low = {c: erring[c].steps.median_ci for c in CREDITS}
    overlap = low["auto"][0] <= low["none"][1] and low["none"][0] <= low["auto"][1]
    one, two = converged(1), converged(2)
    return {
        "runs": runs,
        "svfb_auto_converged_1_late": one,
        "svfb_auto_converged_2_late": two,
        "converges_in_90_percent": one >= 0.9 * runs and two >= 0.9 * runs,
        "on_time_identical_to_none": bool(
            (
                on_time["auto"].metrics.steps_to_convergence.tobytes()
                == on_time["none"].metrics.steps_to_convergence.tobytes()
            )
            and (
                on_time["auto"].metrics.teaching_signals.tobytes()
                == on_time["none"].metrics.teaching_signals.tobytes()
            )
        ),
        "erring_median_steps": {c: finite_or_none(erring[c].steps.median) for c in CREDITS},
        "erring_median_ci": {c: [finite_or_none(x) for x in low[c]] for c in CREDITS},
        "erring_converged_share": {c: erring[c].converged_share for c in CREDITS},
        "erring_within_noise": overlap,
    }
