"""The learners: SVFB, its baselines, and a registry by name."""

from __future__ import annotations

from svfb.learners.base import LearnerConfig, LearnerParams, LearnerState
from svfb.learners.feedback import FeedbackConfig
from svfb.learners.qlearning import QLearningConfig
from svfb.learners.svfb import SVFBConfig
from svfb.learners.svrl import SVRLConfig

LEARNERS: dict[str, type[LearnerConfig]] = {
    cls.name: cls for cls in (SVFBConfig, FeedbackConfig, QLearningConfig, SVRLConfig)
}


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
    "FeedbackConfig",
    "LearnerConfig",
    "LearnerParams",
    "LearnerState",
    "QLearningConfig",
    "SVFBConfig",
    "SVRLConfig",
    "make_learner",
]
