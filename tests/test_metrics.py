"""Metrics on small hand-made step records, and summaries on hand-computed samples."""

from __future__ import annotations

import math

import numpy as np

from svfb.metrics import run_metrics, steps_to_convergence, trial_correctness
from svfb.record import STEP_COLUMNS, StepRecord


def record_of(runs, n_trials):
    """runs: per run, a list of trials, each a list of (action, intended, feedback, guidance, state)."""
    cols = {
        k: []
        for k in (
            "trial",
            "state",
            "guidance",
            "recalled",
            "action",
            "intended",
            "feedback",
            "reward",
            "outcome",
        )
    }
    offsets = [0]
    for run in runs:
        for t, trial in enumerate(run):
            for a, want, fb, g, s in trial:
                for k, v in zip(
                    ("trial", "action", "intended", "feedback", "guidance", "state"),
                    (t, a, want, fb, g, s),
                    strict=True,
                ):
                    cols[k].append(v)
                cols["recalled"].append(-1)
                cols["reward"].append(0.0)
                cols["outcome"].append(0)
        offsets.append(len(cols["trial"]))
    dtypes = STEP_COLUMNS
    return StepRecord(
        run_offsets=np.array(offsets, np.int64),
        q_values_learned=np.zeros(len(runs), np.int32),
        n_trials=n_trials,
        **{k: np.array(v, dtypes[k]) for k, v in cols.items()},
    )


OK, BAD = (1, 1, 1, -1, 0), (0, 1, -1, -1, 0)


def test_convergence_on_hand_made_runs():
    record = record_of(
        [
            [[OK, OK], [OK], [OK]],  # every trial correct: 0 steps
            [[BAD, OK], [OK, OK], [OK]],  # last incorrect trial is the first: 2 steps
            [[OK], [BAD, OK, OK], [OK]],  # through the end of trial 1: 1 + 3 = 4 steps
            [[OK], [OK], [OK, BAD]],  # last trial incorrect: not converged
            [[OK], [OK]],  # its third trial never happened: counted incorrect, not converged
        ],
        n_trials=3,
    )
    stc = steps_to_convergence(record)
    assert stc[0] == 0 and stc[1] == 2 and stc[2] == 4
    assert math.isnan(stc[3]) and math.isnan(stc[4])
    correct = trial_correctness(record)
    assert correct.tolist()[2] == [True, False, True]


def test_teaching_signals_count_up_to_convergence():
    guided_bad = (0, 1, -1, 5, 0)
    record = record_of([[[guided_bad, OK], [OK, (1, 1, 1, 2, 1)]]], n_trials=2)
    m = run_metrics(record, undesired=np.array([False, True]))
    assert m.steps_to_convergence[0] == 2
    assert m.feedback[0] == 2 and m.negative_feedback[0] == 1 and m.guidance[0] == 1
    assert m.teaching_signals[0] == 3
    assert m.total_guidance[0] == 2 and m.total_steps[0] == 4
    assert m.states[0] == 2 and m.undesired_states[0] == 1 and m.steps_in_undesired_states[0] == 1
