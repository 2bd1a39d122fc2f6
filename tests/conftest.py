"""Shared fixtures: the paper's tasks, built once per test session, and the example learner."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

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


@pytest.fixture
def example_learner():
    """The learner of examples/average_feedback_learner.py, registered for one test and
    forgotten after it (so the registry-parametrised tests see the package's own)."""
    import svfb.learners

    path = Path(__file__).parents[1] / "examples" / "average_feedback_learner.py"
    spec = importlib.util.spec_from_file_location("average_feedback_learner", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's cache finds the config's params by module name
    spec.loader.exec_module(module)
    configs, specs = dict(svfb.learners.LEARNERS), dict(svfb.learners._SPEC_BY_NAME)
    svfb.learners.register_learner(module.SPEC)
    yield module
    svfb.learners.LEARNERS.clear()
    svfb.learners.LEARNERS.update(configs)
    svfb.learners._SPEC_BY_NAME.clear()  # the registry's own index, kept in step with LEARNERS
    svfb.learners._SPEC_BY_NAME.update(specs)
    sys.modules.pop(spec.name, None)
