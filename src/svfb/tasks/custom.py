"""Tasks users write themselves: states, actions, a transition function, start states and a
goal test become a :class:`FiniteTask` (docs/teach-your-own-task.md).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from svfb.errors import TaskError, one_line
from svfb.tasks.finite import FiniteTask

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

    The task is checked as it is built, for everything the engine and the console
    assume of it (docs/teach-your-own-task.md lists the checks): each given function is
    callable, and a call that raises is named with its arguments; states and their
    shown names and action names are distinct; every next state is listed and each
    transition's probabilities are numbers that sum to 1; the start states are listed,
    not goals or failures, with weights that are not negative; and a goal can be
    reached from every start state.

    Raises:
        TaskError: one line naming the first state, action, probability or function
            that is wrong.
    """
    _check_functions(
        name,
        transition=transition,
        is_goal=is_goal,
        is_failure=is_failure,
        reward=reward,
        undesired=undesired,
        state_name=state_name,
        render=render,
    )
    state_list = list(states)
    index: dict[State, int] = {}
    for state in state_list:
        if state in index:
            raise TaskError(f"task {name!r}: state {state!r} is listed twice")
        index[state] = len(index)
    actions = tuple(actions)
    if not state_list or not actions:
        raise TaskError(f"task {name!r} needs at least one state and one action")
    _check_action_names(name, actions)
    failing = is_failure or (lambda state: False)
    goal = np.array([bool(_call(name, "is_goal", is_goal, s)) for s in state_list])
    ends = goal | np.array([bool(_call(name, "is_failure", failing, s)) for s in state_list])

    outcomes: list[list[list[tuple[int, float]]]] = []
    for s, state in enumerate(state_list):
        row = []
        for action in actions:
            # An ending state is never acted in; it keeps a placeholder self-loop.
            result = (
                {state: 1.0} if ends[s] else _call(name, "transition", transition, state, action)
            )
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
                    given = _call(
                        name, "reward", reward, state_list[s], actions[a], state_list[s_next]
                    )
                    rewards[s, a, k] = _number(name, given, state_list[s], actions[a])
                else:
                    rewards[s, a, k] = 1.0 if goal[s_next] else -1.0 if ends[s_next] else 0.0
    terminal = ends[next_world] | ends[:, None, None]
    success = goal[next_world] & ~ends[:, None, None]

    start = _start_weights(name, index, ends, start_states)
    flagged = (
        np.array([bool(_call(name, "undesired", undesired, s)) for s in state_list])
        if undesired
        else np.zeros(n_worlds, bool)
    )
    names = _state_names(name, state_list, state_name)
    task = FiniteTask(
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
    task.check_goal_reachable()
    return task


def _check_functions(name: str, **functions: Any) -> None:
    """Every function build_task was given is callable (a set for ``undesired`` is not)."""
    for key, function in functions.items():
        if function is not None and not callable(function):
            raise TaskError(
                f"task {name!r}: {key} must be a function, got {type(function).__name__}"
                + (
                    " (give lambda state: state in THE_SET)"
                    if isinstance(function, set | frozenset)
                    else ""
                )
            )


def _check_action_names(name: str, actions: tuple[str, ...]) -> None:
    """Action names are text and distinct: the teacher, the page and the step files name
    actions by them, and a repeated one hides another action."""
    seen: set[str] = set()
    for action in actions:
        if not isinstance(action, str) or not action:
            raise TaskError(f"task {name!r}: action names must be non-empty text, got {action!r}")
        if action in seen:
            raise TaskError(f"task {name!r}: action {action!r} is listed twice")
        seen.add(action)


def _state_names(
    name: str, states: list[State], state_name: Callable[[Any], str]
) -> tuple[str, ...]:
    """Each state's shown name, distinct: the page and the step files name states by them."""
    names: list[str] = []
    first: dict[str, State] = {}
    for state in states:
        shown = _call(name, "state_name", state_name, state)
        if not isinstance(shown, str):
            raise TaskError(
                f"task {name!r}: state_name({state!r}) returned {type(shown).__name__}, not text"
            )
        if shown in first:
            raise TaskError(
                f"task {name!r}: states {first[shown]!r} and {state!r} are both named {shown!r}"
            )
        first[shown] = state
        names.append(shown)
    return tuple(names)


def _start_weights(
    name: str,
    index: Mapping[State, int],
    ends: np.ndarray,
    start_states: Iterable[State] | Mapping[State, float],
) -> np.ndarray:
    """The start states as unnormalised weights over the states, each checked."""
    start = np.zeros(len(index))
    starts = start_states if isinstance(start_states, Mapping) else {s: 1.0 for s in start_states}
    for state, weight in starts.items():
        if state not in index:
            raise TaskError(f"task {name!r}: start state {state!r} is not among the states")
        if ends[index[state]]:
            raise TaskError(f"task {name!r}: start state {state!r} is a goal or a failure")
        value = _number(name, weight, state, None, "start weight")
        if value < 0:
            raise TaskError(f"task {name!r}: start state {state!r} has a negative weight")
        start[index[state]] += value
    if start.sum() <= 0:
        raise TaskError(f"task {name!r}: needs at least one start state with a positive weight")
    return start


def _call(name: str, what: str, function: Callable[..., Any], *args: Any) -> Any:
    """``function(*args)``, a failure of the user's code named with the arguments it had."""
    try:
        return function(*args)
    except TaskError:
        raise
    except Exception as error:  # the user's own function: whatever it raises is theirs
        shown = ", ".join(repr(a) for a in args)
        raise TaskError(
            one_line(f"task {name!r}: {what}({shown}) raised {type(error).__name__}: {error}")
        ) from None


def _number(name: str, value: Any, state: State, action: str | None, what: str = "reward") -> float:
    """A finite number the user's function gave, or a one-line refusal."""
    where = f"({state!r}, {action!r})" if action is not None else f" of {state!r}"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise TaskError(f"task {name!r}: {what}{where} is not a number: {value!r}") from None
    if not np.isfinite(number):
        raise TaskError(f"task {name!r}: {what}{where} is not finite: {value!r}")
    return number


def _outcomes(
    name: str, index: Mapping[State, int], state: State, action: str, result: Any
) -> list[tuple[int, float]]:
    """``transition``'s result as ``[(next state index, probability)]``."""
    listed = result.items() if isinstance(result, Mapping) else [(result, 1.0)]
    outcomes = []
    for s_next, p in listed:
        if not isinstance(s_next, Hashable) or s_next not in index:
            raise TaskError(
                f"task {name!r}: transition({state!r}, {action!r}) leads to {s_next!r},"
                " which is not among the states"
            )
        try:
            p = float(p)
        except (TypeError, ValueError):
            raise TaskError(
                f"task {name!r}: transition({state!r}, {action!r}) gives {s_next!r} the"
                f" probability {p!r}, which is not a number"
            ) from None
        if not p >= 0 or not np.isfinite(p):
            raise TaskError(
                f"task {name!r}: transition({state!r}, {action!r}) gives a negative or non-finite probability"
            )
        outcomes.append((index[s_next], float(p)))
    total = sum(p for _, p in outcomes)
    if not np.isclose(total, 1.0):
        raise TaskError(
            f"task {name!r}: transition({state!r}, {action!r}) probabilities sum to {total}, not 1"
        )
    return outcomes
