"""Shared fixtures: the paper's tasks, built once per test session."""

from __future__ import annotations

import pytest

from svfb.tasks.sorting import make_sorting_task


@pytest.fixture(scope="session")
def large_task():
    return make_sorting_task(condition="large", take_picture=False)


@pytest.fixture(scope="session")
def small_picture_task():
    return make_sorting_task(condition="small", take_picture=True)


@pytest.fixture(scope="session")
def large_picture_task():
    return make_sorting_task(condition="large", take_picture=True)
