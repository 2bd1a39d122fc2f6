"""The step record as an Arrow table, for analysis in dataframes, and as Parquet on disk.

One row per step, with the run it belongs to. pyarrow (and pandas or polars) are imported
only when these functions are called, so ``import svfb`` stays light.

Given the task, a table (and its file) describes itself: its schema metadata holds, under
``svfb.names``, the task's name and the names of its states, actions and outcomes, so
that plain pyarrow reads the steps without the task object::

    names = json.loads(pq.read_schema("steps.parquet").metadata[b"svfb.names"])
    names["states"][state], names["actions"][action], names["outcomes"][str(outcome)]
"""

from __future__ import annotations

import json
import os
import secrets
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from svfb.errors import RecordFileError
from svfb.record import STEP_FIELDS, StepRecord
from svfb.tasks.finite import FiniteTask
from svfb.world import Outcome

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.parquet as pq

RUN_COLUMN = "run"
"""The column that says which run a step belongs to, numbered from 0."""

_N_TRIALS_KEY = b"svfb.n_trials"
_RUNS_KEY = b"svfb.runs"  # JSON: {"n_runs": R, "q_values_learned": [...]}
NAMES_KEY = b"svfb.names"
"""Schema metadata key of the names table (JSON): ``task``, ``states`` (by the ``state`` and
``intended`` columns' values), ``actions`` (``action``, ``intended``, ``guidance`` means the
gesture, not named) and ``outcomes`` (by the ``outcome`` column's value, as text)."""

ROW_GROUP_STEPS = 1 << 20
"""Steps per Parquet row group: what is held in memory at once while writing."""


def step_names(task: FiniteTask) -> dict[str, Any]:
    """The names a step table of ``task`` is read with (stored under :data:`NAMES_KEY`)."""
    return {
        "task": task.name,
        "states": list(task.state_names),
        "actions": list(task.action_names),
        "outcomes": {str(int(o)): o.name.lower() for o in Outcome},
    }


def names_of(table: pa.Table) -> dict[str, Any] | None:
    """The names table a step table (or a Parquet file's schema) carries, or None."""
    text = (table.schema.metadata or {}).get(NAMES_KEY)
    return None if text is None else json.loads(text)


def step_table(record: StepRecord, first_run: int = 0, task: FiniteTask | None = None) -> pa.Table:
    """The record as an Arrow table: a ``run`` column, then one column per step field.

    The step columns share the record's memory (no copy); only the run column is new.
    The table's schema metadata holds the trial count, the number of runs and each
    run's learned Task Model values, so :func:`record_from_table` rebuilds the record,
    and, given ``task``, its names (:func:`step_names`).

    Args:
        record: the step record.
        first_run: the number of the record's first run (when it is one chunk of many).
        task: the task the record was made on, to name its states, actions and outcomes.
    """
    import pyarrow as pa

    lengths = np.diff(record.run_offsets)
    last_run = first_run + record.n_runs
    run_dtype = np.int32 if last_run <= np.iinfo(np.int32).max else np.int64
    runs = np.repeat(np.arange(first_run, last_run, dtype=run_dtype), lengths)
    columns = {RUN_COLUMN: pa.array(runs)}
    for name in STEP_FIELDS:
        columns[name] = pa.array(np.ascontiguousarray(getattr(record, name)))
    table = pa.table(columns)
    metadata = _metadata(record.n_trials, record.n_runs, record.q_values_learned)
    if task is not None:
        metadata[NAMES_KEY] = json.dumps(step_names(task)).encode()
    return table.replace_schema_metadata(metadata)


def record_from_table(table: pa.Table) -> StepRecord:
    """The step record a :func:`step_table` (or a Parquet file of one) holds.

    Raises:
        RecordFileError: the table is not a step table (a column or its metadata is missing,
            or its runs are not in order).
    """
    metadata = table.schema.metadata or {}
    missing = [c for c in (RUN_COLUMN, *STEP_FIELDS) if c not in table.column_names]
    if missing or _N_TRIALS_KEY not in metadata or _RUNS_KEY not in metadata:
        what = f"columns {', '.join(missing)}" if missing else "its svfb metadata"
        raise RecordFileError(f"not a step record: it lacks {what}")
    try:
        n_trials = int(metadata[_N_TRIALS_KEY])
        runs_info = json.loads(metadata[_RUNS_KEY])
        n_runs = int(runs_info["n_runs"])
        learned = np.asarray(runs_info["q_values_learned"], np.int32)
    except (ValueError, KeyError, TypeError) as error:
        raise RecordFileError(
            f"not a step record: its svfb metadata is unreadable ({error})"
        ) from None
    if len(learned) != n_runs:
        raise RecordFileError("not a step record: its metadata lists the wrong number of runs")
    runs = _column(table, RUN_COLUMN)
    if len(runs) and (runs[0] < 0 or runs[-1] >= n_runs or np.any(np.diff(runs) < 0)):
        raise RecordFileError("not a step record: its run column is not runs 0.. in order")
    offsets = np.zeros(n_runs + 1, np.int64)
    np.cumsum(np.bincount(runs, minlength=n_runs), out=offsets[1:])
    return StepRecord(
        run_offsets=offsets,
        q_values_learned=learned,
        n_trials=n_trials,
        **{name: _column(table, name) for name in STEP_FIELDS},
    )


def to_pandas(record: StepRecord) -> Any:
    """The record as a pandas DataFrame, one row per step (numeric columns not copied
    where pandas allows)."""
    return step_table(record).to_pandas(split_blocks=True, self_destruct=True)


def to_polars(record: StepRecord) -> Any:
    """The record as a polars DataFrame, one row per step (no copy of the step columns)."""
    import polars

    return polars.from_arrow(step_table(record))


class ParquetStepWriter:
    """Writes a step record to Parquet chunk by chunk, so a big record never sits whole
    in Arrow or on disk half written.

    Each :meth:`write` appends the next runs as row groups; runs are numbered on from
    those written before. The file appears at ``path`` only when :meth:`close` succeeds
    (it is written beside it and renamed); on an error nothing is left behind.

        with ParquetStepWriter("steps.parquet", n_trials=200, task=task) as writer:
            for chunk in chunks:
                writer.write(chunk)

    Given ``task``, the file names its states, actions and outcomes (:data:`NAMES_KEY`).
    """

    def __init__(
        self, path: str | os.PathLike[str], n_trials: int, task: FiniteTask | None = None
    ) -> None:
        self.path = Path(path)
        self.n_trials = n_trials
        self.task = task
        self._n_runs = 0
        self._learned: list[np.ndarray] = []
        self._writer: pq.ParquetWriter | None = None
        self._partial = _new_partial(self.path)

    def write(self, record: StepRecord, row_group_steps: int = ROW_GROUP_STEPS) -> None:
        """Append ``record``'s runs, a row group of about ``row_group_steps`` steps at a time."""
        if record.n_trials != self.n_trials:
            raise ValueError(f"record has {record.n_trials} trials, the file {self.n_trials}")
        offsets = record.run_offsets
        first = 0
        while first < record.n_runs:
            # Whole runs per group: the first run past the group's step budget ends it.
            last = int(np.searchsorted(offsets, offsets[first] + row_group_steps, "right")) - 1
            last = min(max(last, first + 1), record.n_runs)
            table = step_table(_runs_between(record, first, last), self._n_runs + first)
            self._open(table).write_table(table.replace_schema_metadata(None), table.num_rows)
            first = last
        if self._writer is None:  # a record of no runs still fixes the columns
            self._open(step_table(record))
        self._learned.append(np.asarray(record.q_values_learned, np.int32))
        self._n_runs += record.n_runs

    def _open(self, table: pa.Table) -> pq.ParquetWriter:
        import pyarrow.parquet as pq

        if self._writer is None:
            # The names are known from the start: in the schema, where any reader finds them.
            schema = table.schema.remove_metadata()
            if self.task is not None:
                schema = schema.with_metadata({NAMES_KEY: json.dumps(step_names(self.task))})
            self._writer = pq.ParquetWriter(self._partial, schema)
        return self._writer

    def close(self) -> None:
        """Finish the file and move it into place."""
        if self._writer is None:
            self.abandon()
            raise ValueError("no record was written")
        learned = np.concatenate(self._learned)
        try:
            self._writer.add_key_value_metadata(_metadata(self.n_trials, self._n_runs, learned))
            self._writer.close()
            self._writer = None
            os.replace(self._partial, self.path)
        except BaseException:
            self.abandon()
            raise

    def abandon(self) -> None:
        """Drop what was written: no file appears."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        self._partial.unlink(missing_ok=True)

    def __enter__(self) -> ParquetStepWriter:
        return self

    def __exit__(self, kind, error, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self.abandon()


def write_parquet(
    record: StepRecord,
    path: str | os.PathLike[str],
    row_group_steps: int = ROW_GROUP_STEPS,
    task: FiniteTask | None = None,
) -> None:
    """Write ``record`` to a Parquet file, a row group of about ``row_group_steps`` at a time
    (naming its states, actions and outcomes, given ``task``)."""
    with ParquetStepWriter(path, record.n_trials, task) as writer:
        writer.write(record, row_group_steps)


def read_parquet(path: str | os.PathLike[str]) -> StepRecord:
    """The step record a :func:`write_parquet` file holds.

    Raises:
        RecordFileError: the file is missing, not Parquet, or not a step record.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        file = pq.ParquetFile(path)
        table = file.read()
    except FileNotFoundError:
        raise RecordFileError(f"no such file: {path}") from None
    except (pa.ArrowException, OSError) as error:
        raise RecordFileError(f"{path} is not a readable Parquet file: {error}") from None
    # The writer adds the record's metadata to the file's footer once every run is in,
    # after the schema (with its own metadata) was fixed.
    footer = {k: v for k, v in (file.metadata.metadata or {}).items() if k.startswith(b"svfb.")}
    return record_from_table(
        table.replace_schema_metadata({**(table.schema.metadata or {}), **footer})
    )


def _new_partial(path: Path) -> Path:
    """A new, empty file beside ``path`` to write it under, with the mode any other file
    written gets (0666 less the umask; a temporary file would be 0600)."""
    for _ in range(100):
        partial = path.with_name(f".{path.name}.{secrets.token_hex(4)}.partial")
        try:
            os.close(os.open(partial, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        except FileExistsError:
            continue
        except OSError as error:
            raise RecordFileError(f"cannot write {path}: {error.strerror}") from None
        return partial
    raise RecordFileError(f"cannot write {path}: no free temporary name beside it")


def _metadata(n_trials: int, n_runs: int, learned: np.ndarray) -> dict[bytes, bytes]:
    runs = {"n_runs": int(n_runs), "q_values_learned": np.asarray(learned).tolist()}
    return {_N_TRIALS_KEY: str(int(n_trials)).encode(), _RUNS_KEY: json.dumps(runs).encode()}


def _column(table: pa.Table, name: str) -> np.ndarray:
    column = table.column(name)
    if column.null_count:
        raise RecordFileError(f"not a step record: column {name} has missing values")
    # One chunk converts without a copy; several are joined once.
    chunk = column.combine_chunks() if column.num_chunks != 1 else column.chunk(0)
    return chunk.to_numpy(zero_copy_only=False)


def _runs_between(record: StepRecord, first: int, last: int) -> StepRecord:
    lo, hi = record.run_offsets[first], record.run_offsets[last]
    return StepRecord(
        run_offsets=record.run_offsets[first : last + 1] - lo,
        q_values_learned=record.q_values_learned[first:last],
        n_trials=record.n_trials,
        **{name: getattr(record, name)[lo:hi] for name in STEP_FIELDS},
    )
