"""Questionnaire scoring, checked by hand."""

from __future__ import annotations

import pytest

from svfb.lab.questionnaires import NASA_TLX, SUS, AnswerError, LikertItem, LikertScale


def test_raw_nasa_tlx_is_the_mean_of_six_subscales():
    answers = dict(mental=70, physical=10, temporal=50, performance=30, effort=60, frustration=20)
    assert NASA_TLX.score(answers) == pytest.approx(240 / 6)


def test_sus_by_hand():
    neutral = {f"sus{i}": 3 for i in range(1, 11)}
    assert SUS.score(neutral) == 50.0
    best = {f"sus{i}": 5 if i % 2 else 1 for i in range(1, 11)}
    assert SUS.score(best) == 100.0
    worst = {f"sus{i}": 1 if i % 2 else 5 for i in range(1, 11)}
    assert SUS.score(worst) == 0.0
    # Odd items 4,5,4,4,3 give 3+4+3+3+2 = 15; even items 2,1,2,3,2 give 3+4+3+2+3 = 15.
    mixed = dict(
        zip([f"sus{i}" for i in range(1, 11)], [4, 2, 5, 1, 4, 2, 4, 3, 3, 2], strict=True)
    )
    assert SUS.score(mixed) == 30 * 2.5


def test_likert_reverses_its_reversed_items():
    scale = LikertScale(
        id="ease",
        title="Ease",
        items=(LikertItem("easy", "Easy."), LikertItem("tiring", "Tiring.", reverse=True)),
        low=1,
        high=5,
        points=5,
    )
    assert scale.score({"easy": 4, "tiring": 2}) == 4.0  # (4 + (6 - 2)) / 2
    assert scale.score({"easy": 1, "tiring": 5}) == 1.0


@pytest.mark.parametrize(
    "answers",
    [
        {"mental": 10},
        dict(mental=10, physical=10, temporal=10, performance=10, effort=10, frustration=101),
        dict(mental=10, physical=10, temporal=10, performance=10, effort=10, frustration=2.5),
        dict(mental=10, physical=10, temporal=10, performance=10, effort=10, frustration=True),
        dict(mental=1, physical=1, temporal=1, performance=1, effort=1, frustration=1, extra=1),
    ],
)
def test_bad_answers_are_one_line_errors(answers):
    with pytest.raises(AnswerError) as caught:
        NASA_TLX.score(answers)
    assert "\n" not in str(caught.value) and str(caught.value).startswith("nasa-tlx: ")
