"""One SVFB run whose guidance arrives as raw signals, grounded as it goes.

Raw strokes cannot enter the compiled engine, so the run is stepped in Python with
:class:`svfb.session.InteractiveRun` (the engine's own learner code, in Algorithm 1's
order). The simulated teacher follows the paper's protocol: guidance the first time each
state is met, perfect feedback. Given the engine's stream and start states of a run and
exact symbols, it reproduces the engine's run step for step (tests/signals).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from svfb.learners.svfb import SVFBConfig
from svfb.record import StepRecord
from svfb.session import InteractiveRun
from svfb.signals.grounding import OnlineClustering
from svfb.signals.quality import adjusted_rand_index
from svfb.tasks.finite import FiniteTask
from svfb.world import Outcome

Draw = Callable[[int], tuple[Any, str]]
"""The teacher's hand: the action meant -> (a raw signal for it, the true gesture's name)."""

CHECKPOINTS = (5, 10, 15, 20, 25, 30, 40, 50, 75, 100, 150, 200)
"""Strokes read after which the grounding's quality is measured."""


@dataclass(frozen=True)
class GroundedRun:
    """One run's steps and how its grounding fared."""

    record: StepRecord
    ari_at: dict[int, float]  # strokes read -> ARI of the grounding against true meanings
    gestures_at: dict[int, tuple[int, int]]  # strokes read -> (gestures found, shapes used)
    final_ari: float
    gestures_found: int  # gestures holding a signal at the end
    gestures_used: int  # distinct shapes the teacher drew
    signals_read: int
    regroundings: int  # signals passed again to the learner after they were re-grounded


def grounded_run(
    task: FiniteTask,
    intended: np.ndarray,
    starts: np.ndarray,
    stream: np.ndarray,
    grounding: OnlineClustering,
    draw: Draw,
    n_trials: int,
) -> GroundedRun:
    """Step one SVFB run of ``n_trials`` trials.

    Args:
        task: the task.
        intended: ``[S]`` the teacher's intended action per perceived state.
        starts: ``[n_trials]`` the start world state of each trial.
        stream: the run's random stream (``uint64[1]``), as the engine deals it.
        grounding: turns each raw signal into a gesture id (its ``max_gestures`` sizes the
            learner's tables, since the number of gestures is not known in advance).
        draw: the teacher's hand.
        n_trials: trials to run.
    """
    run = InteractiveRun(task, SVFBConfig(), n_signals=grounding.max_gestures)
    run.stream = np.array(stream, np.uint64).copy()
    signal_in_state = np.full(task.n_states, -1, np.int64)
    guided_for = np.full(task.n_states, -1, np.int64)
    meanings: list[int] = []
    shapes: list[str] = []
    ari_at: dict[int, float] = {}
    gestures_at: dict[int, tuple[int, int]] = {}
    steps: dict[str, list] = {name: [] for name in _FIELDS}
    regroundings = 0
    for trial in range(n_trials):
        run.start_trial(int(starts[trial]))
        while True:
            s = run.state
            wanted = int(intended[s])
            given = -1
            guidance = None
            if guided_for[s] != wanted:
                guided_for[s] = wanted
                raw, shape = draw(wanted)
                reading = grounding.read(raw, s)
                signal_in_state[s] = reading.signal_index
                given = guidance = reading.gesture
                meanings.append(wanted)
                shapes.append(shape)
                if len(meanings) in CHECKPOINTS:
                    ari_at[len(meanings)] = adjusted_rand_index(
                        np.array(meanings), grounding.labels
                    )
                    gestures_at[len(meanings)] = (grounding.n_gestures, len(set(shapes)))
            elif signal_in_state[s] >= 0:
                current = grounding.gesture_of(int(signal_in_state[s]))
                if current != run.recalled_signal(s):
                    guidance = current
                    regroundings += 1
            result = run.act(guidance)
            feedback = 1.0 if result.action == wanted else -1.0
            if signal_in_state[s] >= 0:
                grounding.feedback(int(signal_in_state[s]), result.action, feedback)
            run.give_feedback(feedback)
            for name, value in zip(
                _FIELDS,
                (
                    trial,
                    s,
                    given,
                    result.recalled,
                    result.action,
                    wanted,
                    int(feedback),
                    result.reward,
                    result.outcome,
                ),
                strict=True,
            ):
                steps[name].append(value)
            if result.outcome != Outcome.CONTINUES:
                break
    n = len(steps["trial"])
    learned = int(np.sum(run.learner_state.task_values != SVFBConfig().initial_value))
    record = StepRecord(
        run_offsets=np.array([0, n], np.int64),
        q_values_learned=np.array([learned], np.int32),
        n_trials=n_trials,
        **{name: np.array(steps[name], dtype) for name, dtype in _FIELDS.items()},
    )
    return GroundedRun(
        record=record,
        ari_at=ari_at,
        gestures_at=gestures_at,
        final_ari=adjusted_rand_index(np.array(meanings), grounding.labels),
        gestures_found=grounding.n_gestures,
        gestures_used=len(set(shapes)),
        signals_read=len(meanings),
        regroundings=regroundings,
    )


_FIELDS = {
    "trial": np.int32,
    "state": np.int32,
    "guidance": np.int16,
    "recalled": np.int16,
    "action": np.int8,
    "intended": np.int8,
    "feedback": np.int8,
    "reward": np.float32,
    "outcome": np.int8,
}


def concatenate_records(records: list[StepRecord]) -> StepRecord:
    """Runs' records laid end to end into one record (all of one ``n_trials``)."""
    lengths = np.array([r.n_steps for r in records], np.int64)
    offsets = np.zeros(len(records) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return StepRecord(
        run_offsets=offsets,
        q_values_learned=np.concatenate([r.q_values_learned for r in records]),
        n_trials=records[0].n_trials,
        **{name: np.concatenate([getattr(r, name) for r in records]) for name in _FIELDS},
    )
