"""TAMER, tabular (Knox & Stone 2009, "Interactively shaping agents via human reinforcement").

TAMER fits a model ``Ĥ(s, a)`` of the human's reinforcement and acts greedily on it,
myopically (it plans no return). With one-hot (tabular) features, the gradient step
``Ĥ(s,a) += α (h - Ĥ(s,a))`` and greedy choice are exactly FB's update with γ = 0 and
FB's choice, so TAMER here shares FB's code. What makes it TAMER is Knox & Stone's
credit assignment: a human's reinforcement is about one of the steps of a window before
it lands, not necessarily the last. TAMER credits it with ``feedback_credit="auto"``
(:mod:`svfb.learners.credit`: the window's delays weighed by how consistent the feedback
is under each), where FB credits the step it lands on. Under an on-time, consistent
teacher the two take the same actions; ``tests/test_peers.py`` checks both.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar, Literal

from svfb.learners import feedback
from svfb.learners.feedback import FeedbackConfig


@dataclass(frozen=True)
class TamerConfig(FeedbackConfig):
    """Tabular TAMER: FB's update and choice, with TAMER's credit window over recent steps."""

    name: ClassVar[str] = "tamer"
    alias_of: ClassVar[str | None] = "fb"

    feedback_credit: Literal["none", "auto"] = "auto"
    """Which action a feedback is about: auto (TAMER's credit window, the delay worked out
    from the feedback) or none (the one just taken, FB's rule)."""


SPEC = replace(feedback.SPEC, config=TamerConfig, value_meaning="Ĥ entries moved from 0.5")
