"""Step files describe themselves: the names of a task's states, actions and outcomes are
in the Parquet file, readable with plain pyarrow, without the task object."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from svfb import Experiment, make_learner, simulate
from svfb.dataframes import NAMES_KEY, names_of, read_parquet, step_table, write_parquet

KITCHEN = Path(__file__).resolve().parent / "fixtures" / "kitchen.py"


def test_a_parquet_step_file_names_its_states_actions_and_outcomes(tmp_path):
    task = runpy.run_path(str(KITCHEN))["kitchen"]()
    record = simulate(Experiment(task, make_learner("svfb"), n_trials=5), n_runs=2, seed=1)
    path = tmp_path / "steps.parquet"
    write_parquet(record, path, row_group_steps=7, task=task)

    # Plain pyarrow: the schema carries the names table.
    names = json.loads(pq.read_schema(path).metadata[NAMES_KEY])
    assert names["task"] == "kitchen"
    assert names["states"] == list(task.state_names)
    assert names["actions"] == ["left", "right", "grasp", "fill", "release"]
    assert names["outcomes"] == {
        "0": "continues",
        "1": "succeeded",
        "2": "failed",
        "3": "truncated",
    }
    table = pq.read_table(path)
    assert names_of(table) == names
    first_state = table.column("state")[0].as_py()
    assert names["states"][first_state] == task.state_names[record.state[0]]
    # ... and the file still reads back as the same record.
    back = read_parquet(path)
    np.testing.assert_array_equal(back.action, record.action)
    # An in-memory table names them too; without the task it has no names table.
    assert names_of(step_table(record, task=task)) == names
    assert names_of(step_table(record)) is None
