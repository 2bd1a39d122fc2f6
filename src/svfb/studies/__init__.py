"""The studies, by name: the paper's two and those beyond the paper.

``STUDIES`` is the one registry ``svfb study NAME``, ``svfb reproduce``, the reports and
the golden tests read. Adding a study is one module here (a
:class:`~svfb.studies.base.Study` naming its renderer), one line below, and its renderer
in :mod:`svfb.report.studies`.
"""

from __future__ import annotations

from svfb.studies.base import Study, StudyResult, StudySettings, study_json
from svfb.studies.cost import CostStudy
from svfb.studies.late_feedback import LateFeedbackStudy
from svfb.studies.paper import RobotProtocolStudy, SimulationStudy
from svfb.studies.raw_signals import RawSignalsStudy
from svfb.studies.relearning import RelearningStudy
from svfb.studies.robustness import RobustnessStudy
from svfb.studies.wrong_feedback import WrongFeedbackStudy

STUDIES: dict[str, type[Study]] = {
    study.name: study
    for study in (
        SimulationStudy,
        RobotProtocolStudy,
        RobustnessStudy,
        RelearningStudy,
        CostStudy,
        WrongFeedbackStudy,
        RawSignalsStudy,
        LateFeedbackStudy,
    )
}
"""Every study by the name ``svfb study NAME`` takes."""

PAPER_STUDIES = ("simulation", "robot-protocol")
"""The two studies ``svfb reproduce`` runs, in its order."""


def study_named(name: str) -> type[Study]:
    """The study registered as ``name``; a one-line ConfigError naming the choices otherwise."""
    from svfb.errors import ConfigError

    try:
        return STUDIES[name]
    except KeyError:
        raise ConfigError(f"unknown study {name!r}; choose from {', '.join(STUDIES)}") from None


__all__ = [
    "PAPER_STUDIES",
    "STUDIES",
    "Study",
    "StudyResult",
    "StudySettings",
    "study_json",
    "study_named",
]
