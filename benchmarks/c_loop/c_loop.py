"""Build and call the plain C loop of svfb_loop.c over a setting's exported tables.

Benchmark code: it exists to measure the compiled engine against, and to check that the
engine's runs are the ones a plain loop over the same streams gives.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from svfb.engine import Experiment, RunSetup, deal_runs
from svfb.learners.svfb import SVFBConfig
from svfb.record import STEP_COLUMNS, STEP_FIELDS, StepRecord
from svfb.teacher import TeacherConfig

SOURCE = Path(__file__).with_name("svfb_loop.c")
COMPILE_FLAGS = ("-O2", "-ffp-contract=off", "-shared", "-fPIC")
"""``-ffp-contract=off``: no fused multiply-adds, so every value rounds as numba's does."""


class _Tables(ctypes.Structure):
    _fields_ = [
        ("n_worlds", ctypes.c_int32),
        ("n_actions", ctypes.c_int32),
        ("n_outcomes", ctypes.c_int32),
        ("n_states", ctypes.c_int32),
        ("n_signals", ctypes.c_int32),
        ("n_trials", ctypes.c_int32),
        ("time_limit", ctypes.c_int32),
        ("next_world", ctypes.c_void_p),
        ("cumulative", ctypes.c_void_p),
        ("reward", ctypes.c_void_p),
        ("terminal", ctypes.c_void_p),
        ("success", ctypes.c_void_p),
        ("observation", ctypes.c_void_p),
        ("intended", ctypes.c_void_p),
        ("alpha", ctypes.c_double),
        ("initial_value", ctypes.c_double),
    ]


class _Columns(ctypes.Structure):
    _fields_ = [(name, ctypes.c_void_p) for name in STEP_FIELDS] + [("capacity", ctypes.c_int64)]


def compiler() -> str | None:
    """The system C compiler, or None if there is none."""
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def build(directory: Path) -> CLoop:
    """Compile svfb_loop.c into ``directory`` and load it.

    Raises:
        RuntimeError: there is no C compiler, or it failed.
    """
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler (cc) on this machine")
    library = Path(directory) / "libsvfb_loop.so"
    done = subprocess.run(
        [cc, *COMPILE_FLAGS, "-o", str(library), str(SOURCE), "-lm"],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise RuntimeError(f"{cc} failed on {SOURCE.name}: {done.stderr.strip()}")
    return CLoop(ctypes.CDLL(str(library)))


@dataclass(frozen=True)
class Prepared:
    """A setting's tables and runs in the form the C loop takes, kept alive while it runs."""

    tables: _Tables
    arrays: tuple[np.ndarray, ...]
    setup: RunSetup
    signal_of: np.ndarray
    n_runs: int
    n_trials: int


def _address(array: np.ndarray) -> int:
    return array.ctypes.data


class CLoop:
    """The three paths of the C loop: no record, in-loop summary, full record."""

    def __init__(self, library: ctypes.CDLL) -> None:
        self._library = library
        for name in ("svfb_loop_bare", "svfb_loop_summary", "svfb_loop_record"):
            getattr(library, name).restype = ctypes.c_int64

    @staticmethod
    def prepare(experiment: Experiment, n_runs: int, seed: int) -> Prepared:
        """Export the tables and deal the runs, as :func:`svfb.engine.simulate` would."""
        if not isinstance(experiment.learner, SVFBConfig):
            raise ValueError("the C loop implements SVFB only")
        if experiment.teacher != TeacherConfig() or experiment.changed_task is not None:
            raise ValueError("the C loop implements the paper's perfect teacher on one task")
        task = experiment.task
        arrays = (
            np.ascontiguousarray(task.next_world, np.int32),
            np.ascontiguousarray(task.cumulative_probability, np.float64),
            np.ascontiguousarray(task.reward, np.float64),
            np.ascontiguousarray(task.terminal, np.uint8),
            np.ascontiguousarray(task.success, np.uint8),
            np.ascontiguousarray(task.observation, np.int32),
            np.ascontiguousarray(experiment.intended_actions()[0], np.int32),
        )
        tables = _Tables(
            task.n_worlds,
            task.n_actions,
            task.next_world.shape[2],
            task.n_states,
            experiment.n_signals,
            experiment.n_trials,
            task.time_limit,
            *(_address(a) for a in arrays),
            experiment.learner.alpha,
            experiment.learner.initial_value,
        )
        setup = deal_runs(task, experiment.teacher, n_runs, experiment.n_trials, seed)
        signal_of = np.ascontiguousarray(setup.signal_tables[:, :, 0], np.int32)
        return Prepared(tables, arrays, setup, signal_of, n_runs, experiment.n_trials)

    def _runs(self, p: Prepared) -> tuple:
        return (
            ctypes.byref(p.tables),
            ctypes.c_int64(p.n_runs),
            ctypes.c_void_p(_address(p.setup.streams)),
            ctypes.c_void_p(_address(p.setup.starts)),
            ctypes.c_void_p(_address(p.signal_of)),
        )

    def bare(self, p: Prepared) -> np.ndarray:
        """Every run with no record; returns each run's number of steps."""
        steps = np.zeros(p.n_runs, np.int64)
        total = self._library.svfb_loop_bare(*self._runs(p), ctypes.c_void_p(_address(steps)))
        _check(total)
        return steps

    def summary(self, p: Prepared) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every run with an in-loop summary: (steps, steps to convergence, teaching signals)."""
        steps = np.zeros(p.n_runs, np.int64)
        stc = np.zeros(p.n_runs)
        signals = np.zeros(p.n_runs)
        total = self._library.svfb_loop_summary(
            *self._runs(p), *(ctypes.c_void_p(_address(a)) for a in (steps, stc, signals))
        )
        _check(total)
        return steps, stc, signals

    def record(self, p: Prepared, capacity: int) -> StepRecord:
        """Every run's full step record, in columns of ``capacity`` steps allocated first."""
        dtypes = STEP_COLUMNS
        columns = {name: np.empty(capacity, dtypes[name]) for name in STEP_FIELDS}
        out = _Columns(*(_address(columns[name]) for name in STEP_FIELDS), capacity)
        steps = np.zeros(p.n_runs, np.int64)
        learned = np.zeros(p.n_runs, np.int32)
        total = self._library.svfb_loop_record(
            *self._runs(p),
            ctypes.c_void_p(_address(steps)),
            ctypes.c_void_p(_address(learned)),
            ctypes.byref(out),
        )
        _check(total)
        offsets = np.zeros(p.n_runs + 1, np.int64)
        np.cumsum(steps, out=offsets[1:])
        return StepRecord(
            run_offsets=offsets,
            q_values_learned=learned,
            n_trials=p.n_trials,
            **{name: columns[name][:total] for name in STEP_FIELDS},
        )


def _check(total: int) -> None:
    if total == -1:
        raise RuntimeError("the C loop's record columns are too small for these runs")
    if total == -2:
        raise MemoryError("the C loop could not allocate its tables")
