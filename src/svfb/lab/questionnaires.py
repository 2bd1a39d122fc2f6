"""The study's questionnaires and their scoring: raw NASA-TLX, SUS and custom Likert scales.

Each questionnaire lists its items with their allowed answers, checks a participant's
answers, and turns them into one score (and per-item values for the export).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from svfb.errors import ConfigError


class AnswerError(ConfigError):
    """Answers that do not fit their questionnaire: a missing item, or a value out of range."""


@dataclass(frozen=True)
class LikertItem:
    id: str
    text: str
    reverse: bool = False  # agreement means less of what the scale measures


@dataclass(frozen=True)
class Questionnaire:
    """Items with integer answers from ``low`` to ``high``, and how they make one score."""

    id: str
    title: str
    items: tuple[LikertItem, ...]
    low: int
    high: int

    @property
    def item_ids(self) -> tuple[str, ...]:
        return tuple(item.id for item in self.items)

    def check(self, answers: Mapping[str, object]) -> dict[str, int]:
        """The answers as integers, one per item; :class:`AnswerError` for anything else."""
        unknown = sorted(set(answers) - set(self.item_ids))
        if unknown:
            raise AnswerError(f"{self.id}: unknown item {unknown[0]!r}")
        checked: dict[str, int] = {}
        for item in self.item_ids:
            if item not in answers:
                raise AnswerError(f"{self.id}: item {item!r} is not answered")
            value = answers[item]
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise AnswerError(f"{self.id}: item {item!r} must be a number, got {value!r}")
            if value != int(value) or not self.low <= value <= self.high:
                raise AnswerError(
                    f"{self.id}: item {item!r} must be a whole number {self.low}..{self.high}, got {value!r}"
                )
            checked[item] = int(value)
        return checked

    def score(self, answers: Mapping[str, object]) -> float:
        raise NotImplementedError


@dataclass(frozen=True)
class NasaTlx(Questionnaire):
    """Raw NASA-TLX (Hart, 2006): six subscales rated 0..100, the score is their mean.

    Performance is rated from "perfect" (0) to "failure" (100), so that a higher
    value is more workload on every subscale and no item is reversed.
    """

    def score(self, answers: Mapping[str, object]) -> float:
        checked = self.check(answers)
        return sum(checked.values()) / len(self.items)


@dataclass(frozen=True)
class SystemUsabilityScale(Questionnaire):
    """SUS (Brooke, 1996): ten items rated 1..5, scored 0..100.

    Odd items are worded positively and contribute ``answer - 1``; even items
    negatively and contribute ``5 - answer``; the sum (0..40) is multiplied by 2.5.
    """

    def score(self, answers: Mapping[str, object]) -> float:
        checked = self.check(answers)
        total = 0
        for number, item in enumerate(self.item_ids, start=1):
            total += checked[item] - 1 if number % 2 == 1 else 5 - checked[item]
        return total * 2.5


@dataclass(frozen=True)
class LikertScale(Questionnaire):
    """Custom items rated 1..points; the score is the mean, reversed items counted as ``points + 1 - answer``."""

    points: int = 7
    anchors: tuple[str, str] = ("Strongly disagree", "Strongly agree")

    def score(self, answers: Mapping[str, object]) -> float:
        checked = self.check(answers)
        values = [
            self.points + 1 - checked[item.id] if item.reverse else checked[item.id]
            for item in self.items
        ]
        return sum(values) / len(values)


NASA_TLX = NasaTlx(
    id="nasa-tlx",
    title="NASA-TLX (raw)",
    items=(
        LikertItem("mental", "Mental demand: how mentally demanding was the task?"),
        LikertItem("physical", "Physical demand: how physically demanding was the task?"),
        LikertItem("temporal", "Temporal demand: how hurried or rushed was the pace of the task?"),
        LikertItem(
            "performance",
            "Performance: how successful were you in accomplishing what you were asked to do? (0 perfect, 100 failure)",
        ),
        LikertItem(
            "effort",
            "Effort: how hard did you have to work to accomplish your level of performance?",
        ),
        LikertItem(
            "frustration",
            "Frustration: how insecure, discouraged, irritated, stressed and annoyed were you?",
        ),
    ),
    low=0,
    high=100,
)

SUS = SystemUsabilityScale(
    id="sus",
    title="System Usability Scale",
    items=tuple(
        LikertItem(f"sus{i}", text)
        for i, text in enumerate(
            (
                "I think that I would like to use this system frequently.",
                "I found the system unnecessarily complex.",
                "I thought the system was easy to use.",
                "I think that I would need the support of a technical person to be able to use this system.",
                "I found the various functions in this system were well integrated.",
                "I thought there was too much inconsistency in this system.",
                "I would imagine that most people would learn to use this system very quickly.",
                "I found the system very cumbersome to use.",
                "I felt very confident using the system.",
                "I needed to learn a lot of things before I could get going with this system.",
            ),
            start=1,
        )
    ),
    low=1,
    high=5,
)

BUILT_IN: dict[str, Questionnaire] = {NASA_TLX.id: NASA_TLX, SUS.id: SUS}
