"""Tasks users write themselves: states, actions, a transition function, start states and a
goal test become a :class:`FiniteTask` (docs/teach-your-own-task.md).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from svfb.tasks.finite import FiniteTask, TaskError

State = Hashable
Transition = Callable[[Any, str], Any]


def build_task(
    name: str,
    states: Iterable[State],
    actions: Sequence[str],
    transition: Transition,
    start_states: Iterable[State] | Mapping[State, float],
    is_goal: Callable[[Any], bool],
    *,
    is_failure: Callable[[Any], bool] | None = None,
    reward: Callable[[Any, str, Any], float] | None = None,
    undesired: Callable[[Any], bool] | None = None,
    time_limit: int = 100,
    state_name: Callable[[Any], str] = str,
    render: Callable[[Any], Any] | None = None,
) -> FiniteTask:
    """A finite task from plain Python: the robot perceives each state exactly.

    Args:
        name: the task's short name.
        states: every state (any hashable values: tuples, strings, ints).
        actions: the action names, in the order the teacher breaks ties in (the first
            of several equally good actions is the one it intends).
        transition: ``transition(state, action)`` returns the next state, or for a
            stochastic task a mapping ``{next_state: probability}``. It is called only
            for states that are neither goals nor failures.
        start_states: the states trials start in, equally likely, or a mapping
            ``{state: probability}``.
        is_goal: whether a state is a goal; entering one ends the trial as a success.
        is_failure: whether a state ends the trial unsuccessfully (a pit, a crash).
        reward: the goal-based reward ``reward(state, action, next_state)``; by default
            +1 for entering a goal, -1 for entering a failure and 0 otherwise, so the
            teacher's intended actions follow shortest paths to a goal.
        undesired: states a teacher would rather avoid (counted in reports only).
        time_limit: steps after which a trial is cut short.
        state_name: how each state is shown.
        render: how the teaching console draws a state, ``render(state)``: an SVG string,
            or a mapping ``{"state": name, "actions": [names]}``; without it the console
            shows a panel of the state's and actions' names.

    Raises:
        TaskError: naming the first state, action or probability that is wrong.
    """
    state_list = list(states)
    index: dict[State, int] = {}
    for state in state_list:
        if state in index:
            raise TaskError(f"task {name!r}: state {state!r} is listed twice")
        index[state] = len(index)
    actions = tuple(actions)
    if not state_list or not actions:
        raise TaskError(f"task {name!r} needs at least one state and one action")
    failing = is_failure or (lambda state: False)
    ends = np.array([bool(is_goal(s)) or bool(failing(s)) for s in state_list])
    goal = np.array([bool(is_goal(s)) for s in state_list])

    outcomes: list[list[list[tuple[int, float]]]] = []
    for s, state in enumerate(state_list):
        row = []
        for action in actions:
            # An ending state is never acted in; it keeps a placeholder self-loop.
            result = {state: 1.0} if ends[s] else transition(state, action)
            row.append(_outcomes(name, index, state, action, result))
        outcomes.append(row)

    n_worlds, n_actions = len(state_list), len(actions)
    n_outcomes = max(len(o) for row in outcomes for o in row)
    next_world = np.tile(
        np.arange(n_worlds, dtype=np.int32)[:, None, None], (1, n_actions, n_outcomes)
    )
    probability = np.zeros((n_worlds, n_actions, n_outcomes))
    rewards = np.zeros_like(probability)
    for s, row in enumerate(outcomes):
        for a, listed in enumerate(row):
            for k, (s_next, p) in enumerate(listed):
                next_world[s, a, k] = s_next
                probability[s, a, k] = p
                if ends[s]:
                    continue
                if reward is not None:
                    rewards[s, a, k] = float(reward(state_list[s], actions[a], state_list[s_next]))
                else:
                    rewards[s, a, k] = 1.0 if goal[s_next] else -1.0 if ends[s_next] else 0.0
    terminal = ends[next_world] | ends[:, None, None]
    success = goal[next_world] & ~ends[:, None, None]

    start = np.zeros(n_worlds)
    starts = start_states if isinstance(start_states, Mapping) else {s: 1.0 for s in start_states}
    for state, weight in starts.items():
        if state not in index:
            raise TaskError(f"task {name!r}: start state {state!r} is not among the states")
        if ends[index[state]]:
            raise TaskError(f"task {name!r}: start state {state!r} is a goal or a failure")
        start[index[state]] += float(weight)
    if start.sum() <= 0 or np.any(start < 0):
        raise TaskError(f"task {name!r}: needs at least one start state with a positive weight")

    flagged = (
        np.array([bool(undesired(s)) for s in state_list])
        if undesired
        else np.zeros(n_worlds, bool)
    )
    names = tuple(state_name(s) for s in state_list)
    return FiniteTask(
        name=name,
        state_names=names,
        action_names=actions,
        next_world=next_world,
        probability=probability,
        reward=rewards,
        terminal=terminal,
        success=success,
        observation=np.arange(n_worlds, dtype=np.int32),
        start_probability=start / start.sum(),
        undesired=flagged,
        time_limit=time_limit,
        render_hook=None if render is None else (lambda world: render(state_list[world])),
    )


def _outcomes(
    name: str, index: Mapping[State, int], state: State, action: str, result: Any
) -> list[tuple[int, float]]:
    """``transition``'s result as ``[(next state index, probability)]``."""
    listed = result.items() if isinstance(result, Mapping) else [(result, 1.0)]
    outcomes = []
    for s_next, p in listed:
        if s_next not in index:
            raise TaskError(
                f"task {name!r}: transition({state!r}, {action!r}) leads to {s_next!r},"
                " which is not among the states"
            )
        if p < 0:
            raise TaskError(
                f"task {name!r}: transition({state!r}, {action!r}) gives a negative probability"
            )
        outcomes.append((index[s_next], float(p)))
    total = sum(p for _, p in outcomes)
    if not np.isclose(total, 1.0):
        raise TaskError(
            f"task {name!r}: transition({state!r}, {action!r}) probabilities sum to {total}, not 1"
        )
    return outcomes
