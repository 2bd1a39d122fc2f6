"""Tidy export of a study: CSV and Parquet tables, and the taught sessions as a Minari dataset.

Tables (one file of each format per table): ``steps`` (one row per step), ``signals``
(one row per feedback or guidance signal), ``answers`` (one row per questionnaire item),
``participant_conditions`` (one row per participant x condition; ``taught`` is false,
and ``converged`` and ``steps_to_convergence`` null, for a condition started but never
taught) and ``participants``.
Files are written under temporary names and renamed once all are complete.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from svfb.lab.database import AT_END, StudyDatabase
from svfb.lab.outcomes import TaughtCondition, taught_conditions
from svfb.lab.protocol import Condition
from svfb.tasks.sorting import SortingTask
from svfb.teach.replay import LoggedStep
from svfb.world import Outcome

Columns = dict[str, list[Any]]

METRIC_COLUMNS = (
    "training_time_minutes",
    "steps",
    "feedback",
    "negative_feedback",
    "guidance",
    "teaching_signals",
    "states",
    "undesired_states",
    "steps_in_undesired_states",
    "q_values",
)


def score_column(questionnaire: str) -> str:
    return questionnaire.replace("-", "_") + "_score"


def condition_task(condition: Condition) -> str:
    """The task spec a condition teaches, the sorting task's included (``sorting:large-picture``)."""
    if not condition.sorting:
        return str(condition.task)
    return f"sorting:{condition.state_space}{'-picture' if condition.take_picture else ''}"


def _trial_object(taught: TaughtCondition, step: LoggedStep) -> int | None:
    """The object a step's trial sorts, or the named start another task's trial began at
    (None for a start drawn from the task's start distribution)."""
    if isinstance(taught.task, SortingTask):
        return int(taught.task.decode_world(step.world_before).object_index)
    starts = taught.trial_starts
    index = starts[step.trial] if step.trial < len(starts) else -1
    return None if index < 0 else int(index)


def study_tables(
    database: StudyDatabase, taught: list[TaughtCondition] | None = None
) -> dict[str, Columns]:
    """The study's tidy tables, as columns."""
    taught = taught_conditions(database) if taught is None else taught
    protocol = database.protocol
    answers = database.answers()
    scores: dict[tuple[str, str, str], float] = {}
    grouped: dict[tuple[str, str, str], dict[str, int]] = {}
    for a in answers:
        grouped.setdefault((a.participant, a.questionnaire, a.condition), {})[a.item] = a.value
    for key, items in grouped.items():
        scores[key] = protocol.questionnaires[key[1]].score(items)

    steps: Columns = {
        name: []
        for name in (
            "participant",
            "condition",
            "position",
            "session",
            "step",
            "trial",
            "object",
            "state",
            "state_name",
            "guidance",
            "recalled",
            "action",
            "action_name",
            "feedback",
            "outcome",
            "acted_at",
            "feedback_at",
            "teaching_minutes",
        )
    }
    signals: Columns = {
        name: []
        for name in ("participant", "condition", "session", "step", "kind", "value", "time")
    }
    rows: Columns = {
        name: []
        for name in (
            "participant",
            "position",
            "condition",
            "learner",
            "task",
            "state_space",
            "take_picture",
            "signal",
            "pace",
            "session",
            "presentation_order",
            "finished",
            "taught",
            *METRIC_COLUMNS,
            "converged",
            "steps_to_convergence",
            *(score_column(q) for q in protocol.after_each_condition),
        )
    }
    for taught_condition in taught:
        t, p, c = taught_condition, taught_condition.participant, taught_condition.condition
        for i, s in enumerate(t.steps):
            steps["participant"].append(p.id)
            steps["condition"].append(c.id)
            steps["position"].append(t.reference.position)
            steps["session"].append(t.reference.session)
            steps["step"].append(i)
            steps["trial"].append(s.trial)
            # The sorting object on the table; another task's named start of the trial.
            steps["object"].append(_trial_object(t, s))
            steps["state"].append(s.state)
            steps["state_name"].append(t.task.state_names[s.state])
            steps["guidance"].append(s.guidance if s.guidance >= 0 else None)
            steps["recalled"].append(s.recalled if s.recalled >= 0 else None)
            steps["action"].append(s.action)
            steps["action_name"].append(t.task.action_names[s.action])
            steps["feedback"].append(s.feedback)
            steps["outcome"].append(Outcome(s.outcome).name.lower())
            steps["acted_at"].append(s.acted_at)
            steps["feedback_at"].append(s.feedback_at)
            steps["teaching_minutes"].append(float(t.minutes_at_step[i]))
            for kind, value, when in (
                ("guidance", s.guidance, s.acted_at),
                ("feedback", s.feedback, s.feedback_at),
            ):
                if (kind == "guidance" and value >= 0) or (kind == "feedback" and value != 0):
                    signals["participant"].append(p.id)
                    signals["condition"].append(c.id)
                    signals["session"].append(t.reference.session)
                    signals["step"].append(i)
                    signals["kind"].append(kind)
                    signals["value"].append(value)
                    signals["time"].append(when)
        rows["participant"].append(p.id)
        rows["position"].append(t.reference.position)
        rows["condition"].append(c.id)
        rows["learner"].append(c.learner)
        rows["task"].append(condition_task(c))
        # Another task than sorting has no state space or picture: its spec says what it is.
        rows["state_space"].append(c.state_space if c.sorting else None)
        rows["take_picture"].append(c.take_picture if c.sorting else None)
        rows["signal"].append(c.signal)
        rows["pace"].append(c.pace)
        rows["session"].append(t.reference.session)
        rows["presentation_order"].append(p.presentation_order)
        rows["finished"].append(t.finished)
        for name in METRIC_COLUMNS:
            rows[name].append(float(t.table[name]))
        # A condition started but never taught (no step) has not converged: it has no
        # trial at all, so its convergence is unknown (null), not "converged at step 0".
        taught_any = len(t.steps) > 0
        rows["taught"].append(taught_any)
        stc = float(t.metrics.steps_to_convergence[0])
        rows["converged"].append(bool(t.metrics.converged[0]) if taught_any else None)
        rows["steps_to_convergence"].append(None if stc != stc or not taught_any else stc)
        for q in protocol.after_each_condition:
            rows[score_column(q)].append(scores.get((p.id, q, c.id)))

    answer_table: Columns = {
        "participant": [a.participant for a in answers],
        "questionnaire": [a.questionnaire for a in answers],
        "condition": [a.condition if a.condition != AT_END else None for a in answers],
        "item": [a.item for a in answers],
        "value": [a.value for a in answers],
        "time": [a.time for a in answers],
    }
    participants: Columns = {
        name: []
        for name in (
            "participant",
            "arm",
            "conditions",
            "presentation_order",
            "state",
            "completed",
            *(score_column(q) for q in protocol.at_end),
        )
    }
    for p in database.participants():
        participants["participant"].append(p.id)
        participants["arm"].append(p.arm)
        participants["conditions"].append(";".join(p.conditions))
        participants["presentation_order"].append(p.presentation_order)
        participants["state"].append(p.state)
        participants["completed"].append(p.completion_code is not None)
        for q in protocol.at_end:
            participants[score_column(q)].append(scores.get((p.id, q, AT_END)))
    return {
        "steps": steps,
        "signals": signals,
        "answers": answer_table,
        "participant_conditions": rows,
        "participants": participants,
    }


def export_study(
    database: StudyDatabase,
    out: Path,
    minari: bool = False,
    taught: list[TaughtCondition] | None = None,
) -> tuple[list[Path], dict[str, int]]:
    """Write the tidy tables (and optionally the Minari datasets) into ``out``.

    Returns the files written and the row count of each table.
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    taught = taught_conditions(database) if taught is None else taught
    tables = study_tables(database, taught)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with _renamed_when_done(out) as temporary:
        for name, columns in tables.items():
            table = pa.table(columns)
            pacsv.write_csv(table, temporary(f"{name}.csv"))
            pq.write_table(table, temporary(f"{name}.parquet"))
            written += [out / f"{name}.csv", out / f"{name}.parquet"]
    if minari:
        written.append(write_minari(database, taught, out / "minari"))
    counts = {name: len(next(iter(columns.values()), [])) for name, columns in tables.items()}
    return written, counts


@contextmanager
def _renamed_when_done(out: Path) -> Iterator[Any]:
    """Hand out temporary file names in ``out``; rename them all once the block succeeds."""
    pending: list[tuple[Path, Path]] = []

    def temporary(name: str) -> str:
        final = out / name
        path = out / f".{name}.partial"
        pending.append((path, final))
        return str(path)

    try:
        yield temporary
    except BaseException:
        for path, _ in pending:
            path.unlink(missing_ok=True)
        raise
    for path, final in pending:
        os.replace(path, final)


def minari_episodes(taught: TaughtCondition) -> list[dict[str, Any]]:
    """One episode per trial: perceived states, actions, the person's feedback as reward.

    ``infos["guidance"][t]`` is the gesture shown before action ``t`` (-1: none); the
    final observation (after the trial's last action) has none.
    """
    episodes: list[dict[str, Any]] = []
    by_trial: dict[int, list[Any]] = {}
    for s in taught.steps:
        by_trial.setdefault(s.trial, []).append(s)
    for trial in sorted(by_trial):
        steps = by_trial[trial]
        last = steps[-1]
        observations = [s.state for s in steps] + [int(taught.task.observation[last.world_after])]
        episodes.append(
            {
                "observations": observations,
                "actions": [s.action for s in steps],
                "rewards": [float(s.feedback) for s in steps],
                "terminations": [s.outcome in (Outcome.SUCCEEDED, Outcome.FAILED) for s in steps],
                "truncations": [s.outcome == Outcome.TRUNCATED for s in steps],
                "infos": {"guidance": [s.guidance for s in steps] + [-1]},
            }
        )
    return episodes


def write_minari(database: StudyDatabase, taught: list[TaughtCondition], folder: Path) -> Path:
    """One Minari dataset per condition under ``folder`` (``MINARI_DATASETS_PATH=folder`` loads them)."""
    try:
        import gymnasium as gym
        import minari
        import numpy as np
        from minari.data_collector import EpisodeBuffer
    except ImportError:
        from svfb.lab.errors import MissingExtraError

        raise MissingExtraError("--minari needs the 'lab' extra: pip install 'svfb[lab]'") from None
    folder.mkdir(parents=True, exist_ok=True)
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(folder.resolve())  # minari needs it absolute
    try:
        for condition in database.protocol.conditions:
            chosen = [t for t in taught if t.condition.id == condition.id and t.steps]
            if not chosen:
                continue
            task = chosen[0].task
            buffers: list[EpisodeBuffer] = []
            for t in chosen:
                for episode in minari_episodes(t):
                    buffers.append(
                        EpisodeBuffer(
                            id=len(buffers),
                            observations=np.array(episode["observations"], np.int64),
                            actions=np.array(episode["actions"], np.int64),
                            rewards=episode["rewards"],
                            terminations=episode["terminations"],
                            truncations=episode["truncations"],
                            # A list, not an array: minari 0.5 cannot read back 1-D array infos.
                            infos={"guidance": list(episode["infos"]["guidance"])},
                        )
                    )
            dataset_id = f"svfb/{database.protocol.name}-{condition.id}-v0"
            existing = folder / "svfb" / f"{database.protocol.name}-{condition.id}-v0"
            if existing.exists():
                minari.delete_dataset(dataset_id)
            with warnings.catch_warnings():
                # Minari recommends a code link, a contact and an environment; a study of
                # people has no environment to recover, and its contact is in its protocol.
                warnings.filterwarnings("ignore", category=UserWarning, module="minari")
                minari.create_dataset_from_buffers(
                    dataset_id=dataset_id,
                    buffer=buffers,
                    observation_space=gym.spaces.Discrete(task.n_states),
                    action_space=gym.spaces.Discrete(task.n_actions),
                    algorithm_name=f"human teaching ({condition.learner})",
                    author="svfb lab",
                    description=(
                        f"{database.protocol.title}: condition {condition.id} ({condition.learner}, "
                        f"{condition.state_space + ' state space' if condition.sorting else condition.task}). One episode per trial; rewards are the "
                        "teacher's feedback (+1 nod, -1 shake, 0 none); infos['guidance'] the gesture "
                        "shown before each action (-1 none)."
                    ),
                    data_format="arrow",
                )
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
    return folder
