"""The learners: SVFB, its baselines, and a registry by name.

A learner is a module with a config dataclass, a params NamedTuple and three compiled
step functions (``perceive``, ``choose``, ``learn``); it is listed in ``LEARNERS`` and
its functions are registered with :mod:`svfb.learners.dispatch`.
"""

from __future__ import annotations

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
from svfb.learners.base import LearnerConfig, LearnerState
from svfb.learners.coach import CoachConfig
from svfb.learners.feedback import FeedbackConfig
from svfb.learners.preprogrammed import PreprogrammedConfig
from svfb.learners.qlearning import QLearningConfig
from svfb.learners.svfb import SVFBConfig
from svfb.learners.svrl import SVRLConfig
from svfb.learners.tamer import TamerConfig

LEARNERS: dict[str, type[LearnerConfig]] = {}


def _add(config: type[LearnerConfig], module) -> None:
    LEARNERS[config.name] = config
    dispatch.register(config.params_type, module.perceive, module.choose, module.learn)


_add(SVFBConfig, svfb)
_add(FeedbackConfig, feedback)
_add(QLearningConfig, qlearning)
_add(SVRLConfig, svrl)
# Peers for the studies beyond the paper.
_add(TamerConfig, tamer)
_add(AdviseConfig, advise)
_add(AdviseGuidedConfig, advise)
_add(CoachConfig, coach)
_add(PreprogrammedConfig, preprogrammed)


def make_learner(name: str, **settings: float) -> LearnerConfig:
    """The config of learner ``name`` with its paper defaults, some replaced by ``settings``."""
    try:
        cls = LEARNERS[name]
    except KeyError:
        known = ", ".join(LEARNERS)
        raise ValueError(f"unknown learner {name!r}; known learners: {known}") from None
    try:
        config = cls(**settings)
    except TypeError as error:
        raise ValueError(f"{name}: {error}") from None
    config.validate()
    return config


__all__ = [
    "LEARNERS",
    "AdviseConfig",
    "AdviseGuidedConfig",
    "CoachConfig",
    "PreprogrammedConfig",
    "TamerConfig",
    "FeedbackConfig",
    "LearnerConfig",
    "LearnerState",
    "QLearningConfig",
    "SVFBConfig",
    "SVRLConfig",
    "make_learner",
]
