"""The learners: SVFB, its baselines, and a registry by name.

A learner is one module with a config dataclass, a state NamedTuple, its compiled
functions and a :class:`~svfb.learners.base.LearnerSpec` naming them (see
``docs/add-a-learner.md``); adding one is that module and one line in ``SPECS`` below.
The registry is the only list of learners: the studies, the lab and the console take
theirs from it by the learners' flags (:func:`learners_where`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from svfb.errors import ConfigError
from svfb.learners import (
    advise,
    coach,
    dispatch,
    feedback,
    preprogrammed,
    qlearning,
    svfb,
    svrl,
    tamer,
)
from svfb.learners.advise import AdviseConfig, AdviseGuidedConfig
from svfb.learners.base import LearnerConfig, LearnerSpec, LearnerState
from svfb.learners.coach import CoachConfig
from svfb.learners.feedback import FeedbackConfig
from svfb.learners.preprogrammed import PreprogrammedConfig
from svfb.learners.qlearning import QLearningConfig
from svfb.learners.svfb import SVFBConfig
from svfb.learners.svrl import SVRLConfig
from svfb.learners.tamer import TamerConfig

SPECS: tuple[LearnerSpec, ...] = (
    # SVFB, then the paper's baselines, each SVFB without a teaching signal: without
    # guidance (FB), without feedback (SVRL), without either (Q-learning).
    svfb.SPEC,
    feedback.SPEC,
    svrl.SPEC,
    qlearning.SPEC,
    # Peers for the studies beyond the paper.
    tamer.SPEC,
    advise.SPEC,
    advise.GUIDED_SPEC,
    coach.SPEC,
    preprogrammed.SPEC,
)

LEARNERS: dict[str, type[LearnerConfig]] = {}
"""Every learner's config class, by name, in registry order."""

_SPEC_BY_NAME: dict[str, LearnerSpec] = {}


def register_learner(spec: LearnerSpec) -> None:
    """Make a learner defined outside this package known by name, as ``SPECS`` does inside.

    ``make_learner``, the engine and the interactive session then take it like any other.
    """
    name = spec.config.name
    known = _SPEC_BY_NAME.get(name)
    if known is not None and known is not spec:
        raise ConfigError(f"a learner named {name!r} is already registered")
    alias_of = spec.config.alias_of
    if alias_of is not None and alias_of not in _SPEC_BY_NAME:
        raise ConfigError(f"{name} is an alias of {alias_of!r}, which is not registered")
    dispatch.register(spec)
    _SPEC_BY_NAME[name] = spec
    LEARNERS[name] = spec.config


for _spec in SPECS:
    register_learner(_spec)


def learners_where(select: Callable[[type[LearnerConfig]], bool]) -> tuple[str, ...]:
    """The registered learners whose config class ``select`` takes, by name.

    They come in registry order, those taught by feedback first: the order every study
    and table lists learners in.
    """
    taken = [name for name, config in LEARNERS.items() if select(config)]
    return tuple(sorted(taken, key=lambda name: not LEARNERS[name].uses_feedback))


def spec_of(config: LearnerConfig) -> LearnerSpec:
    """The spec of the learner ``config`` configures."""
    return _SPEC_BY_NAME[config.name]


def fresh_state(
    config: LearnerConfig,
    n_states: int,
    n_actions: int,
    n_signals: int = 0,
    meanings: np.ndarray | None = None,
) -> LearnerState:
    """A fresh state of the learner ``config`` configures, as one run of the engine starts it.

    ``meanings[g]`` is the action signal ``g`` means, for a learner that is told; by
    default none is known (-1).
    """
    if meanings is None:
        meanings = np.full(max(n_signals, 1), -1, np.int32)
    meanings = np.asarray(meanings, np.int32)
    return dispatch.new_state(config.params(), n_states, n_actions, n_signals, meanings)


def make_learner(name: str, **settings: float | str) -> LearnerConfig:
    """The config of learner ``name`` with its paper defaults, some replaced by ``settings``."""
    try:
        cls = LEARNERS[name]
    except KeyError:
        known = ", ".join(LEARNERS)
        raise ConfigError(f"unknown learner {name!r}; known learners: {known}") from None
    given: dict[str, Any] = dict(settings)  # numbers, or a choice's name (feedback_credit)
    try:
        config = cls(**given)
    except TypeError as error:
        raise ConfigError(f"{name}: {error}") from None
    config.validate()
    return config


__all__ = [
    "LEARNERS",
    "SPECS",
    "AdviseConfig",
    "AdviseGuidedConfig",
    "CoachConfig",
    "FeedbackConfig",
    "LearnerConfig",
    "LearnerSpec",
    "PreprogrammedConfig",
    "QLearningConfig",
    "SVFBConfig",
    "SVRLConfig",
    "TamerConfig",
    "fresh_state",
    "learners_where",
    "make_learner",
    "register_learner",
    "spec_of",
]
