"""The study's questionnaires and their scoring: raw NASA-TLX, SUS and custom Likert scales.

Each questionnaire lists its items with their allowed answers and the words at both ends
of its scale, checks a participant's answers (every item answered: nothing is filled in
for them), and turns them into one score (and per-item values for the export). A
:class:`Form` asks what is not scored: demographics, free text, attention checks.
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
    anchors: tuple[str, str] | None = None  # the words at both ends, where not the scale's


@dataclass(frozen=True)
class Questionnaire:
    """Items with integer answers from ``low`` to ``high``, and how they make one score."""

    id: str
    title: str
    items: tuple[LikertItem, ...]
    low: int
    high: int
    anchors: tuple[str, str] = ("Strongly disagree", "Strongly agree")  # at low and at high

    def item_anchors(self, item: LikertItem) -> tuple[str, str]:
        return item.anchors if item.anchors is not None else self.anchors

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
            "Performance: how successful were you in accomplishing what you were asked to do?",
            anchors=("Perfect", "Failure"),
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
    anchors=("Very low", "Very high"),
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
    anchors=("Strongly disagree", "Strongly agree"),
)

BUILT_IN: dict[str, Questionnaire] = {NASA_TLX.id: NASA_TLX, SUS.id: SUS}


FORM_KINDS = ("text", "number", "choice")


@dataclass(frozen=True)
class FormItem:
    """One question of a form: free text, a whole number, or one of its options."""

    id: str
    text: str
    kind: str = "text"
    options: tuple[str, ...] = ()
    low: int | None = None  # a number's bounds
    high: int | None = None
    required: bool = True
    expect: str | None = None  # an attention check: the option a reader chooses


MAX_TEXT_ANSWER = 2_000  # characters of a free-text answer


@dataclass(frozen=True)
class Form:
    """Questions that are answered but not scored (demographics, free text, attention checks)."""

    id: str
    title: str
    items: tuple[FormItem, ...]

    def check(self, answers: Mapping[str, object]) -> dict[str, str]:
        """The answers as text, one per answered item; :class:`AnswerError` for anything else."""
        known = {item.id for item in self.items}
        unknown = sorted(set(answers) - known)
        if unknown:
            raise AnswerError(f"{self.id}: unknown item {unknown[0]!r}")
        checked: dict[str, str] = {}
        for item in self.items:
            value = answers.get(item.id)
            if value is None or value == "":
                if item.required:
                    raise AnswerError(f"{self.id}: item {item.id!r} is not answered")
                continue
            checked[item.id] = self._checked(item, value)
        return checked

    def _checked(self, item: FormItem, value: object) -> str:
        where = f"{self.id}: item {item.id!r}"
        if item.kind == "number":
            if isinstance(value, bool) or not isinstance(value, int):
                raise AnswerError(f"{where} must be a whole number, got {value!r}"[:200])
            if (item.low is not None and value < item.low) or (
                item.high is not None and value > item.high
            ):
                raise AnswerError(f"{where} must be from {item.low} to {item.high}, got {value}")
            return str(value)
        if not isinstance(value, str):
            raise AnswerError(f"{where} must be text, got {type(value).__name__}")
        if item.kind == "choice" and value not in item.options:
            raise AnswerError(f"{where} must be one of its options, got {value[:60]!r}")
        if len(value) > MAX_TEXT_ANSWER:
            raise AnswerError(
                f"{where} is too long ({len(value)} characters; at most {MAX_TEXT_ANSWER})"
            )
        if any(ord(c) < 32 and c not in "\n\t" for c in value):
            raise AnswerError(f"{where} holds control characters")
        return value

    def attention_failed(self, answers: Mapping[str, str]) -> list[str]:
        """The attention-check items answered otherwise than expected."""
        return [
            item.id
            for item in self.items
            if item.expect is not None and answers.get(item.id) != item.expect
        ]
