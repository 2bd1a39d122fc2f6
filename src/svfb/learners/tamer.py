"""TAMER, tabular (Knox & Stone 2009, "Interactively shaping agents via human reinforcement").

TAMER fits a model ``Ĥ(s, a)`` of the human's reinforcement and acts greedily on it,
myopically (it plans no return). With one-hot (tabular) features, the gradient step
``Ĥ(s,a) += α (h - Ĥ(s,a))`` and greedy choice are exactly FB's update with γ = 0 and
FB's choice, so TAMER here is a name for FB's code, not a second copy of it;
``tests/test_peers.py`` checks the identity step by step. Knox & Stone's credit
assignment over a window of past steps only matters when feedback is delayed; the
tabular reading here credits the step the feedback lands on.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

from svfb.learners import feedback
from svfb.learners.feedback import FeedbackConfig


@dataclass(frozen=True)
class TamerConfig(FeedbackConfig):
    """Tabular TAMER: FB's settings and code under TAMER's name (Knox & Stone 2009)."""

    name: ClassVar[str] = "tamer"
    alias_of: ClassVar[str | None] = "fb"


SPEC = replace(feedback.SPEC, config=TamerConfig, value_meaning="Ĥ entries moved from 0.5")
