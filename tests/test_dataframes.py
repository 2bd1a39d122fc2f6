"""The step record through Arrow, dataframes and Parquet, and back, exactly."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from svfb.dataframes import (
    RUN_COLUMN,
    ParquetStepWriter,
    read_parquet,
    record_from_table,
    step_table,
    to_pandas,
    to_polars,
    write_parquet,
)
from svfb.engine import Experiment, simulate
from svfb.errors import RecordFileError, UserError
from svfb.learners import make_learner
from svfb.metrics import run_metrics
from svfb.record import STEP_FIELDS, StepRecord
from svfb.teacher import TeacherConfig

pytest.importorskip("pyarrow")


@pytest.fixture(scope="module")
def record(large_task) -> StepRecord:
    teacher = TeacherConfig(wrong_feedback=0.1, missing_guidance=0.2)
    return simulate(Experiment(large_task, make_learner("svfb"), teacher, n_trials=30), 9, seed=4)


def assert_same_record(actual: StepRecord, expected: StepRecord) -> None:
    assert actual.n_trials == expected.n_trials
    np.testing.assert_array_equal(actual.run_offsets, expected.run_offsets, strict=True)
    np.testing.assert_array_equal(actual.q_values_learned, expected.q_values_learned, strict=True)
    for name in STEP_FIELDS:
        np.testing.assert_array_equal(
            getattr(actual, name), getattr(expected, name), err_msg=name, strict=True
        )


def test_the_arrow_table_has_a_row_per_step_and_shares_the_records_memory(record):
    table = step_table(record)
    assert table.num_rows == record.n_steps
    assert table.column_names == [RUN_COLUMN, *STEP_FIELDS]
    runs = table.column(RUN_COLUMN).to_numpy()
    np.testing.assert_array_equal(np.bincount(runs), np.diff(record.run_offsets))
    state = table.column("state").chunk(0)
    assert state.buffers()[1].address == record.state.ctypes.data
    assert_same_record(record_from_table(table), record)


def test_parquet_round_trip_is_exact_in_several_row_groups(record, tmp_path):
    import pyarrow.parquet as pq

    path = tmp_path / "steps.parquet"
    write_parquet(record, path, row_group_steps=100)
    assert pq.ParquetFile(path).num_row_groups > 3
    back = read_parquet(path)
    assert_same_record(back, record)
    assert list(tmp_path.iterdir()) == [path]


def test_a_record_written_in_chunks_reads_back_as_one(large_task, tmp_path):
    experiment = Experiment(large_task, make_learner("q-learning"), n_trials=20)
    whole = simulate(experiment, 6, seed=2)
    path = tmp_path / "chunks.parquet"
    with ParquetStepWriter(path, n_trials=20) as writer:
        for first, last in ((0, 2), (2, 3), (3, 6)):
            lo, hi = whole.run_offsets[first], whole.run_offsets[last]
            writer.write(
                StepRecord(
                    run_offsets=whole.run_offsets[first : last + 1] - lo,
                    q_values_learned=whole.q_values_learned[first:last],
                    n_trials=20,
                    **{name: getattr(whole, name)[lo:hi] for name in STEP_FIELDS},
                )
            )
    back = read_parquet(path)
    assert_same_record(back, whole)
    undesired = large_task.undesired
    assert run_metrics(back, undesired).correct_trials.tolist() == (
        run_metrics(whole, undesired).correct_trials.tolist()
    )


def test_a_failed_write_leaves_no_file(record, tmp_path):
    path = tmp_path / "steps.parquet"
    with pytest.raises(RuntimeError), ParquetStepWriter(path, record.n_trials) as writer:
        writer.write(record)
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_files_that_are_not_step_records_are_one_line_errors(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    with pytest.raises(RecordFileError, match="no such file"):
        read_parquet(tmp_path / "absent.parquet")
    garbage = tmp_path / "garbage.parquet"
    garbage.write_bytes(b"not parquet at all")
    with pytest.raises(RecordFileError, match="not a readable Parquet file"):
        read_parquet(garbage)
    foreign = tmp_path / "foreign.parquet"
    pq.write_table(pa.table({"x": [1, 2]}), foreign)
    with pytest.raises(RecordFileError, match="lacks columns run, trial"):
        read_parquet(foreign)
    assert issubclass(RecordFileError, UserError)


def test_pandas_and_polars_frames_hold_the_steps(record):
    pandas = pytest.importorskip("pandas")
    frame = to_pandas(record)
    assert isinstance(frame, pandas.DataFrame)
    assert len(frame) == record.n_steps
    np.testing.assert_array_equal(frame["action"].to_numpy(), record.action)
    assert frame["reward"].dtype == np.float32
    polars = pytest.importorskip("polars")
    lazy = to_polars(record)
    assert isinstance(lazy, polars.DataFrame)
    per_run = lazy.group_by(RUN_COLUMN).len().sort(RUN_COLUMN)["len"].to_numpy()
    np.testing.assert_array_equal(per_run, np.diff(record.run_offsets))


def test_importing_svfb_does_not_import_pyarrow():
    code = "import sys, svfb, svfb.engine, svfb.metrics; print('pyarrow' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_a_record_of_no_runs_round_trips(record, tmp_path):
    empty = StepRecord(
        run_offsets=np.zeros(1, np.int64),
        q_values_learned=np.zeros(0, np.int32),
        n_trials=record.n_trials,
        **{name: getattr(record, name)[:0] for name in STEP_FIELDS},
    )
    path = tmp_path / "empty.parquet"
    write_parquet(empty, path)
    assert_same_record(read_parquet(path), empty)
