"""What every learner shares: its config's base class, its spec, and per-step helpers.

A learner is one module holding a config dataclass (its settings, each with a
docstring), a state NamedTuple of its own, the compiled ``new_state``, ``perceive``,
``choose``, ``learn`` and ``values_learned``, and a :class:`LearnerSpec` naming them.
The compiled settings (``config.params()``) are derived from the config's fields.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeAlias

import numpy as np
from numba import config as numba_config
from numba import njit

from svfb.compiled import step_function
from svfb.errors import ConfigError
from svfb.seeding import below, uniform


@dataclass(frozen=True)
class LearnerConfig:
    """Settings every learner has. Subclasses set the class attributes below.

    Every field is a number, or one of the names its entry in ``choices`` lists;
    :meth:`params` hands them to the compiled code as a NamedTuple derived from the
    fields (a name as its index among the choices), so no setting is declared twice.
    """

    name: ClassVar[str]
    uses_feedback: ClassVar[bool] = False
    """The teacher gives evaluative feedback (the learner's reward is the feedback)."""
    uses_guidance: ClassVar[bool] = False
    """The teacher gives guidance signals."""
    told_signal_meanings: ClassVar[bool] = False
    """The learner is told which action each signal means (preprogrammed guidance)."""
    choices: ClassVar[dict[str, tuple[str, ...]]] = {}
    """Settings that name one of a few choices; the compiled code gets the choice's index."""
    transfers_recalled_values: ClassVar[bool] = False
    """Algorithm 1's line 8: with a recalled signal, every action of the state takes that
    signal's values (SVFB, SVRL). The ``written`` reading of Table I's #Q-values counts them."""
    alias_of: ClassVar[str | None] = None
    """The learner whose code this one runs under another name (TAMER runs FB's, crediting
    late feedback by default). With on-time, consistent feedback its numbers are the
    other's, so the studies of such teachers leave an alias out; the late-feedback study
    names it."""

    if TYPE_CHECKING:
        # Every learner has a field of this name: the value its tables start at.
        initial_value: float

    @classmethod
    def teachable_by_person(cls) -> bool:
        """A person can teach it in the console: it learns from feedback and is never told
        what a signal means (a person's gestures mean nothing the software knows)."""
        return cls.uses_feedback and not cls.told_signal_meanings

    @classmethod
    def params_type(cls) -> type:
        """The NamedTuple of this config's fields, the form the compiled functions take.

        Its type selects the learner's compiled code (see :mod:`svfb.learners.dispatch`).
        A subclass with the same fields (TAMER of FB, advise-guided of advise) shares its
        parent's type and so its compiled code. The type is an attribute of the config
        class, so that numba's cache can find it again by name.
        """
        names = tuple(f.name for f in fields(cls))  # type: ignore[arg-type]
        for owner in cls.__mro__:
            inherited: Any = owner.__dict__.get("_params")
            if inherited is not None and inherited._fields == names:
                return inherited
        # numba names compiled code after the type's name: it must be unique.
        derived: Any = namedtuple(cls.__name__.removesuffix("Config") + "Params", names)  # type: ignore[misc]
        derived.__module__ = cls.__module__
        derived.__qualname__ = f"{cls.__qualname__}._params"
        cls._params = derived  # type: ignore[attr-defined]
        return derived

    def params(self) -> LearnerParams:
        """The settings as :meth:`params_type`, every one a float (a choice: its index)."""
        return self.params_type()(*(self._number(f.name) for f in fields(self)))

    def _number(self, setting: str) -> float:
        value = getattr(self, setting)
        named = self.choices.get(setting)
        return float(named.index(value)) if named is not None else float(value)

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first setting out of range.

        Every setting must be a finite number; a learner checks its own ranges in
        :meth:`check`.
        """
        for f in fields(self):
            value = getattr(self, f.name)
            named = self.choices.get(f.name)
            if named is not None:
                if value not in named:
                    raise ConfigError(
                        f"{self.name}: {f.name} must be one of {', '.join(named)}, got {value!r}"
                    )
                continue
            try:
                finite = math.isfinite(float(value))
            except (TypeError, ValueError):
                finite = False
            if not finite:
                raise ConfigError(f"{self.name}: {f.name} must be a finite number, got {value!r}")
        self.check()

    def check(self) -> None:
        """Raise :class:`ConfigError` for a setting out of its range (none by default)."""

    def require(self, setting: str, ok: bool, expected: str) -> None:
        """Raise :class:`ConfigError` for ``setting`` unless ``ok``; ``expected`` says the range."""
        if not ok:
            value = getattr(self, setting)
            raise ConfigError(f"{self.name}: {setting}={value} is out of range ({expected})")


if TYPE_CHECKING:

    class LearnerParams(tuple[float, ...]):
        """A learner's settings as its compiled code takes them: ``config.params()``.

        At run time it is the NamedTuple :meth:`LearnerConfig.params_type` derives from
        the config's fields, which mypy cannot see; what it can know is that every field
        is a float, read by the setting's name.
        """

        def __getattr__(self, setting: str) -> float: ...

else:
    LearnerParams = tuple

LearnerState: TypeAlias = tuple[np.ndarray, ...]
"""A learner's state in one run: a NamedTuple of its tables (the learner module's own)."""


class HasTaskValues(Protocol):
    """A learner's state whose values are its ``task_values`` ``[S, A]`` (Q-values)."""

    @property
    def task_values(self) -> np.ndarray: ...


class Compiled(Protocol):
    """A function compiled by numba: ``py_func`` is the Python function it was compiled from.

    :mod:`svfb.learners.dispatch` inlines ``py_func`` into the engine.
    """

    py_func: Callable[..., Any]


class NewState(Compiled, Protocol):
    """``new_state(params, n_states, n_actions, n_signals, meanings) -> state``, once per run.

    ``meanings`` is int32 ``[G]``, the action each signal means (-1 where the learner is
    not told). It may allocate (:func:`state_builder`).
    """

    def __call__(
        self,
        params: LearnerParams,
        n_states: int,
        n_actions: int,
        n_signals: int,
        meanings: np.ndarray,
        /,
    ) -> LearnerState: ...


class Perceive(Compiled, Protocol):
    """``perceive(params, state, s, guidance) -> recalled signal`` (lines 1-8 of Algorithm 1).

    ``guidance`` is the signal given in state ``s`` (-1 for none); the result is the
    signal the learner recalls for ``s`` (-1 for none).
    """

    def __call__(
        self, params: LearnerParams, state: LearnerState, s: int, guidance: int, /
    ) -> int: ...


class Choose(Compiled, Protocol):
    """``choose(params, state, s, stream) -> action`` (line 9); draws only from ``stream``."""

    def __call__(
        self, params: LearnerParams, state: LearnerState, s: int, stream: np.ndarray, /
    ) -> int: ...


class Learn(Compiled, Protocol):
    """``learn(params, state, s, g, a, r, has_reward, s_next, terminal)`` (lines 10-14).

    ``r`` is the feedback for a learner that uses feedback, the task's goal reward
    otherwise; ``has_reward`` is false on a step without feedback; ``g`` is the signal
    :class:`Perceive` recalled.
    """

    def __call__(
        self,
        params: LearnerParams,
        state: LearnerState,
        s: int,
        g: int,
        a: int,
        r: float,
        has_reward: bool,
        s_next: int,
        terminal: bool,
        /,
    ) -> None: ...


class ValuesLearned(Compiled, Protocol):
    """``values_learned(params, state) -> int``: how many values moved from their start."""

    def __call__(self, params: LearnerParams, state: LearnerState, /) -> int: ...


@dataclass(frozen=True, kw_only=True)
class LearnerSpec:
    """Everything the engine and the interactive session need of one learner, by name.

    Every function is compiled (``@state_builder`` for ``new_state``, ``@step_function``
    for the others); each field's type says its signature.

    Attributes:
        config: the config class; ``config.name`` is the learner's registry name and its
            class attributes are the learner's flags.
        new_state: a run's fresh state.
        perceive: lines 1-8 of Algorithm 1.
        choose: line 9.
        learn: lines 10-14.
        values_learned: how many of the learner's state-action values moved from their
            initial value. What counts as a value is the learner's to say.
        value_meaning: what ``values_learned`` counts, in words, for readers of the results.
    """

    config: type[LearnerConfig]
    new_state: NewState
    perceive: Perceive
    choose: Choose
    learn: Learn
    values_learned: ValuesLearned
    value_meaning: str

    def __post_init__(self) -> None:
        # A function left uncompiled would fail deep inside numba's overload resolution.
        # (With NUMBA_DISABLE_JIT, nothing is compiled and the engine runs as Python.)
        if numba_config.DISABLE_JIT:  # type: ignore[attr-defined]
            return
        for name in ("new_state", "perceive", "choose", "learn", "values_learned"):
            if not callable(getattr(getattr(self, name), "py_func", None)):
                raise TypeError(
                    f"{self.config.__name__}'s {name} is not compiled:"
                    " decorate it with @state_builder (new_state) or @step_function"
                )


def state_builder(function: Callable[..., LearnerState]) -> Any:
    """Compile a learner's ``new_state``: run once per run, so it may allocate.

    The result is numba's dispatcher, which its stubs leave untyped; :class:`NewState`,
    the type of ``LearnerSpec.new_state``, says its signature.
    """
    return njit(cache=True, nogil=True)(function)


@njit(cache=True, nogil=True)
def value_table(n_rows: int, n_columns: int, value: float) -> np.ndarray:
    """A fresh float table ``[n_rows, n_columns]`` with every entry at ``value``."""
    # np.empty and a fill rather than np.full: the same table, cheaper to compile (this
    # is compiled on the first simulation of every fresh install).
    table = np.empty((n_rows, n_columns))
    table[:] = value
    return table


@njit(cache=True, nogil=True)
def no_signal_recalled(n_states: int) -> np.ndarray:
    """``[S]`` int32 at -1: the Contingency Model before any signal."""
    recalled = np.empty(n_states, np.int32)
    recalled[:] = -1
    return recalled


@njit(cache=True, nogil=True)
def exploration_rate(epsilon: float) -> np.ndarray:
    """``[1]`` the current ε of a run, lowered in place by :func:`epsilon_greedy`."""
    exploration = np.empty(1)
    exploration[0] = epsilon
    return exploration


@step_function
def count_moved(table: np.ndarray, initial: float) -> int:
    """How many entries of a 2-D, C-contiguous ``table`` differ from ``initial``."""
    # One loop over the whole table, not one per row: a row holds only a few actions,
    # too short for the vectorised loop to pay for its setup (every run counts its table).
    flat = table.reshape(table.size)
    moved = 0
    for i in range(flat.shape[0]):
        moved += flat[i] != initial
    return moved


@step_function
def task_values_learned(params: LearnerParams, state: HasTaskValues) -> int:
    """``values_learned`` of a learner whose values are its ``task_values`` (Q-values)."""
    return count_moved(state.task_values, params.initial_value)


@step_function
def argmax_random_ties(values: np.ndarray, stream: np.ndarray) -> int:
    """Index of the largest value; ties are broken uniformly at random (one draw, only on ties)."""
    best = values[0]
    count = 1
    choice = 0
    for i in range(1, values.shape[0]):
        v = values[i]
        if v > best:
            best = v
            count = 1
            choice = i
        elif v == best:
            count += 1
    if count > 1:
        k = below(stream, count)
        for i in range(values.shape[0]):
            if values[i] == best:
                if k == 0:
                    choice = i
                k -= 1
    return choice


@step_function
def epsilon_greedy(
    values: np.ndarray, exploration: np.ndarray, decay: float, stream: np.ndarray
) -> int:
    """ε-greedy choice with ε in ``exploration[0]``, then ε is lowered by ``decay`` (not below 0)."""
    epsilon = exploration[0]
    if epsilon > 0.0 and uniform(stream) < epsilon:
        action = below(stream, values.shape[0])
    else:
        action = argmax_random_ties(values, stream)
    exploration[0] = max(0.0, epsilon - decay)
    return action


@step_function
def max_value(values: np.ndarray) -> float:
    best = values[0]
    for i in range(1, values.shape[0]):
        if values[i] > best:
            best = values[i]
    return best


def check_learning_rate(config: LearnerConfig) -> None:
    config.require("alpha", 0.0 < config.alpha <= 1.0, "0 < alpha <= 1")  # type: ignore[attr-defined]


def check_exploration(config: LearnerConfig) -> None:
    """The ranges of the discount and ε settings that Q-learning and SVRL share."""
    settings: Any = config
    config.require("gamma", 0.0 <= settings.gamma <= 1.0, "0 <= gamma <= 1")
    config.require("epsilon", 0.0 <= settings.epsilon <= 1.0, "0 <= epsilon <= 1")
    config.require("epsilon_decay", settings.epsilon_decay >= 0.0, "epsilon_decay >= 0")
