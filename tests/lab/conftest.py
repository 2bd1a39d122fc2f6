"""Fixtures of the lab tests: protocols in temporary folders and a study filled by simulated participants."""

from __future__ import annotations

import pytest
from lab_protocols import SMALL_STUDY

from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import parse_protocol
from svfb.lab.simulated import fill_study


@pytest.fixture
def small_protocol():
    return parse_protocol(SMALL_STUDY, "small-study.toml")


@pytest.fixture
def study(tmp_path, small_protocol):
    database = StudyDatabase(tmp_path / "study.db", small_protocol)
    yield database
    database.close()


@pytest.fixture(scope="module")
def filled_study(tmp_path_factory):
    """Four simulated participants through the whole small study (shared by a module's tests)."""
    path = tmp_path_factory.mktemp("filled") / "study.db"
    database = StudyDatabase(path, parse_protocol(SMALL_STUDY, "small-study.toml"))
    ids = fill_study(database, 4, seed=1)
    yield database, ids
    database.close()


@pytest.fixture
def client(study):
    """A test client of the study server on ``study`` (its helpers: test_lab_server)."""
    from test_lab_server import make_client

    with make_client(study) as client:
        yield client
