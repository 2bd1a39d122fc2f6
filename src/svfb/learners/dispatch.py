"""The one hop from the engine (or the interactive session) to a learner's own functions.

The engine calls ``dispatch.choose(params, state, s, stream)``; ``params`` is the
learner's config as its derived NamedTuple (``config.params()``), and its type selects
the :class:`~svfb.learners.base.LearnerSpec` that :func:`register` filed, so the call
lands in that learner module's ``choose``. In compiled code the overloads below inline
the learner's function at compile time (one engine per learner, no per-step branching);
from Python the same compiled function is looked up and called.
"""

from __future__ import annotations

from collections.abc import Callable
from types import FunctionType
from typing import Any, Protocol, TypeVar

import numpy as np
from numba import njit
from numba.core.types import Type as NumbaType
from numba.extending import overload

from svfb.compiled import STEP_FUNCTION_OPTIONS
from svfb.learners.base import LearnerParams, LearnerSpec, LearnerState

F = TypeVar("F", bound=Callable[..., Any])

_SPECS: dict[type, LearnerSpec] = {}
_STEP_OPTIONS: Any = STEP_FUNCTION_OPTIONS  # numba's stubs know no _nrt option


class ParamsNumbaType(Protocol):
    """numba's type of a learner's params NamedTuple, as the overloads below see it."""

    instance_class: type
    """The params NamedTuple's class: it selects the learner."""


def register(spec: LearnerSpec) -> None:
    """File a learner's spec under its params type (configs of the same fields share code)."""
    params_type = spec.config.params_type()
    known = _SPECS.get(params_type)
    if known is not None and known.learn is not spec.learn:
        raise TypeError(
            f"{spec.config.__name__} has the fields of another learner; give it its own"
        )
    _SPECS.setdefault(params_type, spec)


def spec_of(params_type: type) -> LearnerSpec:
    try:
        return _SPECS[params_type]
    except KeyError:
        raise TypeError(f"no learner is registered for {params_type.__qualname__}") from None


def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> LearnerState:
    """A run's fresh learner state; ``meanings[g]`` is the action signal ``g`` means, or -1."""
    return spec_of(type(params)).new_state(params, n_states, n_actions, n_signals, meanings)


def perceive(params: LearnerParams, state: LearnerState, s: int, guidance: int) -> int:
    """Before acting: take the guidance signal (-1 for none); return the recalled signal (-1 for none)."""
    return spec_of(type(params)).perceive(params, state, s, guidance)


def choose(params: LearnerParams, state: LearnerState, s: int, stream: np.ndarray) -> int:
    """Pick the action for perceived state ``s``."""
    return spec_of(type(params)).choose(params, state, s, stream)


def learn(
    params: LearnerParams,
    state: LearnerState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    """After acting: learn from the reward (feedback or goal-based) of action ``a`` in ``s``."""
    spec_of(type(params)).learn(params, state, s, g, a, r, has_reward, s_next, terminal)


def values_learned(params: LearnerParams, state: LearnerState) -> int:
    """How many of the learner's values moved from their start (the spec says which)."""
    return spec_of(type(params)).values_learned(params, state)


def _python_function(compiled: Callable[..., Any]) -> Callable[..., Any]:
    """The Python function a learner's compiled function was made from (numba's ``py_func``),
    as an overload's implementation: :func:`_unannotated`."""
    function: Callable[..., Any] = getattr(compiled, "py_func")  # noqa: B009 (a numba Dispatcher's)
    return _unannotated(function)


def _unannotated(function: F) -> F:
    """``function`` without its annotations, as numba must see an overload's functions.

    numba requires an overload's implementation to take the typing function's parameters
    exactly, annotations included, and the two are annotated for different things (the
    typing function sees numba's types, the implementation the values). The copy shares
    the code, globals and defaults; only the annotations are left out.
    """
    code: Any = function  # a plain Python function: its attributes are read below
    copy = FunctionType(
        code.__code__, code.__globals__, code.__name__, code.__defaults__, code.__closure__
    )
    copy.__qualname__ = code.__qualname__
    copy.__module__ = code.__module__
    copy.__doc__ = code.__doc__
    result: F = copy  # type: ignore[assignment]
    return result


@overload(new_state)
@_unannotated
def _new_state_compiled(
    params: ParamsNumbaType,
    n_states: NumbaType,
    n_actions: NumbaType,
    n_signals: NumbaType,
    meanings: NumbaType,
) -> Callable[..., Any]:
    return _python_function(spec_of(params.instance_class).new_state)


@overload(perceive, jit_options=_STEP_OPTIONS)
@_unannotated
def _perceive_compiled(
    params: ParamsNumbaType, state: NumbaType, s: NumbaType, guidance: NumbaType
) -> Callable[..., Any]:
    return _python_function(spec_of(params.instance_class).perceive)


@overload(choose, jit_options=_STEP_OPTIONS)
@_unannotated
def _choose_compiled(
    params: ParamsNumbaType, state: NumbaType, s: NumbaType, stream: NumbaType
) -> Callable[..., Any]:
    return _python_function(spec_of(params.instance_class).choose)


@overload(learn, jit_options=_STEP_OPTIONS)
@_unannotated
def _learn_compiled(
    params: ParamsNumbaType,
    state: NumbaType,
    s: NumbaType,
    g: NumbaType,
    a: NumbaType,
    r: NumbaType,
    has_reward: NumbaType,
    s_next: NumbaType,
    terminal: NumbaType,
) -> Callable[..., Any]:
    return _python_function(spec_of(params.instance_class).learn)


@overload(values_learned, jit_options=_STEP_OPTIONS)
@_unannotated
def _values_learned_compiled(params: ParamsNumbaType, state: NumbaType) -> Callable[..., Any]:
    return _python_function(spec_of(params.instance_class).values_learned)


def recalled_signal(state: LearnerState, s: int) -> int:
    """The signal the learner's Contingency Model recalls for ``s``; -1 for a learner without one.

    The teacher's robot protocol reads it to decide whether guidance is due.
    """
    # A NamedTuple of the learner module's own: its fields are known only by name.
    if "recalled_signal" in getattr(type(state), "_fields", ()):
        return int(state.recalled_signal[s])  # type: ignore[attr-defined]
    return -1


@overload(recalled_signal, jit_options=_STEP_OPTIONS)
@_unannotated
def _recalled_signal_compiled(state: NumbaType, s: NumbaType) -> Callable[..., int]:
    if "recalled_signal" in getattr(state, "fields", ()):
        return lambda state, s: state.recalled_signal[s]
    return lambda state, s: -1


def off_intended_states(state: LearnerState, path_states: np.ndarray, intended: np.ndarray) -> int:
    """In how many of ``path_states`` the intended action is not the only one of highest
    Task Model value (``task_values``): a tie counts, since the learner may break it
    either way (see :func:`svfb.policy.off_policy_states`). -1 for a learner without task
    values, which has no such greedy policy to check."""
    if "task_values" not in getattr(type(state), "_fields", ()):
        return -1
    return int(_off_intended(state.task_values, path_states, intended))  # type: ignore[attr-defined]


@overload(off_intended_states)
@_unannotated
def _off_intended_states_compiled(
    state: NumbaType, path_states: NumbaType, intended: NumbaType
) -> Callable[..., int]:
    if "task_values" in getattr(state, "fields", ()):
        return lambda state, path_states, intended: _off_intended(
            state.task_values, path_states, intended
        )
    return lambda state, path_states, intended: -1


@njit(cache=True, nogil=True)
def _off_intended(values: np.ndarray, path_states: np.ndarray, intended: np.ndarray) -> int:
    off = 0
    for j in range(path_states.shape[0]):
        s = path_states[j]
        wanted = values[s, intended[s]]
        for a in range(values.shape[1]):
            if a != intended[s] and values[s, a] >= wanted:
                off += 1
                break
    return off
