"""An example learner: the average feedback each action got in each state, chosen greedily.

Run it: ``python examples/average_feedback_learner.py``. docs/add-a-learner.md walks
through it; inside the package it would be ``src/svfb/learners/<name>.py`` and one
line in ``svfb.learners.SPECS`` instead of the ``register_learner`` call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.learners import register_learner
from svfb.learners.base import (
    LearnerConfig,
    LearnerSpec,
    argmax_random_ties,
    count_moved,
    state_builder,
    value_table,
)


@dataclass(frozen=True)
class AverageFeedbackConfig(LearnerConfig):
    """Greedy on the mean feedback of each (state, action)."""

    name: ClassVar[str] = "average-feedback"
    uses_feedback: ClassVar[bool] = True

    initial_value: float = 0.5
    """The value of an action before its first feedback (above 0: untried actions are tried)."""

    def check(self) -> None:
        self.require("initial_value", -1.0 <= self.initial_value <= 1.0, "-1 to 1")


class AverageFeedbackState(NamedTuple):
    means: np.ndarray  # [S, A] mean feedback so far
    counts: np.ndarray  # [S, A] feedback received


@state_builder
def new_state(params, n_states, n_actions, n_signals, meanings):
    return AverageFeedbackState(
        value_table(n_states, n_actions, params.initial_value), np.zeros((n_states, n_actions))
    )


@step_function
def perceive(params, state, s, guidance):
    return -1  # takes no guidance


@step_function
def choose(params, state, s, stream):
    return argmax_random_ties(state.means[s], stream)


@step_function
def learn(params, state, s, g, a, r, has_reward, s_next, terminal):
    if has_reward:
        state.counts[s, a] += 1.0
        state.means[s, a] += (r - state.means[s, a]) / state.counts[s, a]


@step_function
def values_learned(params, state):
    return count_moved(state.counts, 0.0)


SPEC = LearnerSpec(
    config=AverageFeedbackConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=values_learned,
    value_meaning="(state, action) pairs that received feedback",
)

if __name__ == "__main__":
    from svfb.engine import Experiment, simulate
    from svfb.learners import make_learner
    from svfb.metrics import run_metrics
    from svfb.tasks.sorting import make_sorting_task

    register_learner(SPEC)
    task = make_sorting_task(condition="large")
    record = simulate(Experiment(task, make_learner("average-feedback"), n_trials=200), 100)
    print(f"mean steps to convergence: {np.nanmean(run_metrics(record).steps_to_convergence):.0f}")
