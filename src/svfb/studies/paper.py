"""The paper's two studies: the simulation of its Section IV and the robot protocol of Section V.

Each is a :class:`~svfb.studies.base.Study`: config -> runs -> a result holding the
per-run metrics and the curves the figures need, which turns into the JSON files
``svfb reproduce`` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from svfb import readings
from svfb.compiled import compile_ahead
from svfb.engine import Experiment, simulate
from svfb.errors import ConfigError
from svfb.learners import LEARNERS, make_learner
from svfb.metrics import RunMetrics, cumulative_by_step, run_metrics
from svfb.readings import (
    CONVERGENCE_READINGS,
    DEFAULT_CONVERGENCE_READING,
    DEFAULT_Q_VALUE_READING,
    DEFAULT_STATE_READING,
    Q_VALUE_READINGS,
    STATE_READINGS,
)
from svfb.record import StepRecord
from svfb.studies.base import Progress, Study
from svfb.tasks.finite import FiniteTask
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig
from svfb.teacher_time import (
    PAPER_TIME_MODEL,
    TeacherTimeModel,
    cumulative_by_minute,
    minutes_to_convergence,
)

SIMULATION_MODELS = ("q-learning", "svrl", "fb", "svfb")
"""Fig. 5's four models, in the paper's order. The paper compares these, so the simulation
names them (``SimulationConfig.models``, ``svfb reproduce --models``) rather than taking
learners by their flags."""
ROBOT_MODELS = ("svfb", "fb")
"""Table I's two models: the robot protocol compares SVFB with FB (``RobotConfig.models``)."""
CONDITIONS = ("small", "large")

# The paper's figures, Section IV (maximum over 100 runs).
PAPER_MAX_STEPS = {"q-learning": 2359, "svrl": 1052, "fb": 391, "svfb": 102}
PAPER_MAX_TEACHING_SIGNALS = {"fb": 391, "svfb": 126}
PAPER_SVFB_SIGNALS = {"feedback": 102, "guidance": 24}

TABLE_ONE_ROWS = (
    "steps",
    "feedback",
    "negative_feedback",
    "guidance",
    "states",
    "undesired_states",
    "steps_in_undesired_states",
    "q_values",
)
TABLE_ONE_LABELS = {
    "training_time_minutes": "training time (min, measured)",
    "steps": "#steps",
    "feedback": "#feedback",
    "negative_feedback": "#negative feedback",
    "guidance": "#guidance",
    "states": "#states",
    "undesired_states": "#undesired states",
    "steps_in_undesired_states": "#steps in undesired states",
    "q_values": "#Q-values",
}
"""Table I's row labels for a session a person taught (its minutes come from its clock)."""
MODELLED_TABLE_ONE_LABELS = {
    **TABLE_ONE_LABELS,
    "training_time_minutes": "training time (min, modelled)",
}
"""Table I's row labels for simulated runs: their minutes are the teacher time model's
(two parameters fitted to the paper's four training times), not a measurement."""
# The paper's Table I, averaged over its four experiments per cell.
PAPER_TABLE_ONE = {
    "small": {
        "svfb": dict(
            training_time_minutes=25,
            steps=135,
            feedback=135,
            negative_feedback=42,
            guidance=29,
            states=36,
            undesired_states=8,
            steps_in_undesired_states=10,
            q_values=265,
        ),
        "fb": dict(
            training_time_minutes=33,
            steps=235,
            feedback=235,
            negative_feedback=135,
            guidance=0,
            states=51,
            undesired_states=14,
            steps_in_undesired_states=29,
            q_values=164,
        ),
    },
    "large": {
        "svfb": dict(
            training_time_minutes=31,
            steps=166,
            feedback=165,
            negative_feedback=33,
            guidance=50,
            states=61,
            undesired_states=8,
            steps_in_undesired_states=10,
            q_values=450,
        ),
        "fb": dict(
            training_time_minutes=67,
            steps=470,
            feedback=466,
            negative_feedback=296,
            guidance=0,
            states=108,
            undesired_states=23,
            steps_in_undesired_states=70,
            q_values=359,
        ),
    },
}
TABLE_ONE_DEFINITIONS = {
    "training_time_minutes": (
        "the teacher time model's minutes for the run's steps and guidance signals"
        " (svfb.teacher_time, fitted to the paper's own training times)"
    ),
    "steps": "steps of the whole run (every action the robot took)",
    "feedback": "steps on which the teacher gave feedback (+1 or -1)",
    "negative_feedback": "steps on which the teacher gave feedback -1",
    "guidance": "steps on which the teacher gave a guidance signal",
    "states": f"reading `{DEFAULT_STATE_READING}`: "
    + readings.STATE_DEFINITIONS[DEFAULT_STATE_READING],
    "undesired_states": "distinct undesired perceived states the robot chose an action in",
    "steps_in_undesired_states": "steps taken in an undesired perceived state",
    "q_values": f"reading `{DEFAULT_Q_VALUE_READING}`: "
    + readings.Q_VALUE_DEFINITIONS[DEFAULT_Q_VALUE_READING],
}
"""Each Table I row, as svfb counts it over a whole run; the paper defines none of them."""
# Section V's relative reductions of SVFB against FB, in percent (small, large), as the
# paper states them; "signals" is feedback plus guidance.
PAPER_REDUCTIONS = {
    "steps": (42, 64),
    "signals": (30, 53),
    "states": (29, 43),
    "undesired_states": (42, 65),
    "steps_in_undesired_states": (65, 85),
}
# Section V: "the feedback-only model converged after at most 36 minutes, while the model
# with guidance converged within 17 minutes. In the large state space however, the
# feedback-only model did not completely converge after an hour of training, while the
# model with guidance converged after at most 24 minutes."
PAPER_CONVERGED_MINUTES = {
    ("small", "svfb"): "at most 17",
    ("small", "fb"): "at most 36",
    ("large", "svfb"): "at most 24",
    ("large", "fb"): "not all after 60",
}
PRESENTATIONS = {"small": 2, "large": 3}
N_ORDERS = 4


def table_one(metrics: RunMetrics) -> dict[str, float]:
    """Table I's rows for a set of runs, each the mean over the runs of a whole-run total."""
    totals = {
        "steps": metrics.total_steps,
        "feedback": metrics.total_feedback,
        "negative_feedback": metrics.total_negative_feedback,
        "guidance": metrics.total_guidance,
        "states": metrics.states,
        "undesired_states": metrics.undesired_states,
        "steps_in_undesired_states": metrics.steps_in_undesired_states,
        "q_values": metrics.q_values,
    }
    return {row: float(np.mean(totals[row])) for row in TABLE_ONE_ROWS}


@dataclass(frozen=True)
class TableOneRuns:
    """Table I's rows for one condition and model, per run, with every reading.

    ``rows`` holds each row under its default reading (and the training time);
    ``states`` and ``q_values`` every reading of those two rows; ``minutes_to_convergence``
    and ``steps_to_convergence`` every convergence reading (NaN: the run never converged).
    """

    rows: dict[str, np.ndarray]
    states: dict[str, np.ndarray]
    q_values: dict[str, np.ndarray]
    steps_to_convergence: dict[str, np.ndarray]
    minutes_to_convergence: dict[str, np.ndarray]

    def means(self) -> dict[str, float]:
        return {row: float(np.mean(values)) for row, values in self.rows.items()}


def table_one_runs(
    record: StepRecord,
    task: FiniteTask,
    learner: str,
    time_model: TeacherTimeModel = PAPER_TIME_MODEL,
) -> TableOneRuns:
    """Every Table I row of a record, per run, under every reading of the paper's undefined rows."""
    metrics = run_metrics(record, task.undesired)
    states = {name: readings.state_reading(name, record, task) for name in STATE_READINGS}
    q_values = {
        name: readings.q_value_reading(name, record, learner, task.n_actions)
        for name in Q_VALUE_READINGS
    }
    steps: dict[str, np.ndarray] = {
        name: readings.steps_to_convergence(record, name, task) for name in CONVERGENCE_READINGS
    }
    rows = {
        "training_time_minutes": time_model.training_minutes(record),
        "steps": metrics.total_steps,
        "feedback": metrics.total_feedback,
        "negative_feedback": metrics.total_negative_feedback,
        "guidance": metrics.total_guidance,
        "states": states[DEFAULT_STATE_READING],
        "undesired_states": metrics.undesired_states,
        "steps_in_undesired_states": metrics.steps_in_undesired_states,
        "q_values": q_values[DEFAULT_Q_VALUE_READING],
    }
    return TableOneRuns(
        rows=rows,
        states=states,
        q_values=q_values,
        steps_to_convergence=steps,
        minutes_to_convergence={
            name: minutes_to_convergence(time_model, record, value) for name, value in steps.items()
        },
    )


@dataclass(frozen=True)
class RunOutcomes:
    """How a set of runs ended: converged (default reading) and on the intended policy.

    ``on_policy`` and ``known`` are None for a learner without a Task Model greedy policy;
    ``known`` counts the runs whose final values the record could rebuild.
    """

    runs: int
    converged: int
    on_policy: int | None
    known: int | None

    def as_dict(self) -> dict[str, int | None]:
        return {
            "runs": self.runs,
            "converged_runs": self.converged,
            "on_intended_policy_runs": self.on_policy,
            "policy_known_runs": self.known,
        }

    def describe(self) -> str:
        """E.g. "81/100 converged, 32/100 on the intended policy"."""
        text = f"{self.converged}/{self.runs} converged"
        if self.on_policy is None:
            return text + ", no greedy policy to check"
        unknown = "" if self.known == self.runs else f" ({self.runs - (self.known or 0)} unknown)"
        return text + f", {self.on_policy}/{self.runs} on the intended policy{unknown}"


def run_outcomes(steps_to_convergence: np.ndarray, off_policy: np.ndarray | None) -> RunOutcomes:
    """:class:`RunOutcomes` of runs' steps to convergence (NaN: not converged) and their
    :func:`svfb.policy.off_policy_states` (None: no greedy policy to check)."""
    converged = int(np.count_nonzero(~np.isnan(steps_to_convergence)))
    runs = len(steps_to_convergence)
    if off_policy is None:
        return RunOutcomes(runs, converged, None, None)
    return RunOutcomes(
        runs,
        converged,
        int(np.count_nonzero(off_policy == 0)),
        int(np.count_nonzero(off_policy >= 0)),
    )


# --- Section IV: simulation ------------------------------------------------------------


@dataclass(frozen=True)
class SimulationConfig:
    """The paper's simulation: large condition without TakePicture, objects drawn uniformly."""

    runs: int = 100
    trials: int = 200
    seed: int = 0
    models: tuple[str, ...] = SIMULATION_MODELS
    convergence: str = DEFAULT_CONVERGENCE_READING

    def validate(self) -> None:
        if self.convergence not in CONVERGENCE_READINGS:
            raise ConfigError(
                f"unknown convergence reading {self.convergence!r};"
                f" choose from {', '.join(CONVERGENCE_READINGS)}"
            )
        if self.runs < 1:
            raise ConfigError(f"--runs must be at least 1, got {self.runs}")
        if self.trials < 1:
            raise ConfigError(f"trials must be at least 1, got {self.trials}")
        if not self.models:
            raise ConfigError("the simulation needs at least one model")
        for model in self.models:
            if model not in LEARNERS:
                raise ConfigError(f"unknown model {model!r}; choose from {', '.join(LEARNERS)}")


@dataclass
class SimulationResult:
    """Per model: the metrics under the config's convergence reading, steps to
    convergence under every reading (``convergence[model][reading]``), and per run the
    states on the intended paths where the final greedy policy is not the intended one
    (``off_policy[model]``, :func:`svfb.policy.off_policy_states`; only for models with a
    greedy policy of their Task Model)."""

    config: SimulationConfig
    metrics: dict[str, RunMetrics] = field(default_factory=dict)
    convergence: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    off_policy: dict[str, np.ndarray] = field(default_factory=dict)

    def outcome_counts(self, model: str) -> RunOutcomes:
        """How many of ``model``'s runs converged and how many end on the intended policy."""
        return run_outcomes(self.metrics[model].steps_to_convergence, self.off_policy.get(model))

    def to_json(self) -> dict[str, object]:
        """``simulation.json``: per model, per-run lists (null where a run did not converge)."""
        models = {}
        for model, m in self.metrics.items():
            off = self.off_policy.get(model)
            models[model] = {
                **self.outcome_counts(model).as_dict(),
                "off_policy_states": None if off is None else _nullable(_unknown_as_nan(off)),
                "steps_to_convergence": _nullable(m.steps_to_convergence),
                "teaching_signals": _nullable(m.teaching_signals),
                "feedback": _nullable(m.feedback),
                "guidance": _nullable(m.guidance),
                "steps_to_convergence_by_reading": {
                    reading: _nullable(values)
                    for reading, values in self.convergence.get(model, {}).items()
                },
            }
        return {
            "setup": {
                "condition": "large",
                "take_picture": False,
                "runs": self.config.runs,
                "trials": self.config.trials,
                "seed": self.config.seed,
                "convergence": self.config.convergence,
            },
            **models,
        }


class SimulationStudy(Study[SimulationConfig, SimulationResult]):
    """Section IV: every model on the same seeds (paired runs)."""

    name = "simulation"
    summary = "the paper's simulation (Section IV, Fig. 5): steps and signals to convergence"
    renderer = "svfb.report.studies:SIMULATION"

    def __init__(self, config: SimulationConfig) -> None:
        config.validate()
        super().__init__(config)

    @classmethod
    def from_budget(cls, runs: int, trials: int, seed: int) -> SimulationStudy:
        return cls(SimulationConfig(runs=runs, trials=trials, seed=seed))

    def total_runs(self) -> int:
        return self.config.runs * len(self.config.models)

    def run(self, progress: Progress | None = None) -> SimulationResult:
        config = self.config
        task = make_sorting_task(condition="large", take_picture=False)
        teacher = TeacherConfig(guidance=GuidanceProtocol.NEW_STATES)
        result = SimulationResult(config)
        experiments = {
            model: Experiment(task, make_learner(model), teacher, n_trials=config.trials)
            for model in config.models
        }
        compile_ahead(experiments.values())
        for model, experiment in experiments.items():
            record = simulate(experiment, config.runs, seed=config.seed, progress=progress)
            result.convergence[model] = {
                reading: readings.steps_to_convergence(record, reading, task)
                for reading in CONVERGENCE_READINGS
            }
            result.metrics[model] = readings.metrics_under_reading(
                record, task, config.convergence, result.convergence[model][config.convergence]
            )
            if record.off_policy_states is not None:
                result.off_policy[model] = record.off_policy_states
        return result


# --- Section V: robot protocol ---------------------------------------------------------


@dataclass(frozen=True)
class RobotConfig:
    """The paper's robot protocol, simulated: TakePicture, both conditions, four fixed orders.

    Each of the four presentation orders is run ``replicates`` times (the learner breaks
    ties at random), and the same orders and seeds serve both models.
    """

    replicates: int = 25
    seed: int = 0
    models: tuple[str, ...] = ROBOT_MODELS

    def validate(self) -> None:
        if self.replicates < 1:
            raise ConfigError(f"replicates must be at least 1, got {self.replicates}")


@dataclass
class Fig6Curves:
    """Mean cumulative guidance and negative feedback, by step and by modelled minute."""

    guidance_by_step: np.ndarray
    negative_feedback_by_step: np.ndarray
    minutes: np.ndarray
    guidance_by_minute: np.ndarray
    negative_feedback_by_minute: np.ndarray


@dataclass
class RobotResult:
    """Per condition and model: the run metrics, Table I's rows under every reading, Fig. 6's curves."""

    config: RobotConfig
    orders: list[list[int]]
    metrics: dict[str, dict[str, RunMetrics]] = field(default_factory=dict)
    table_runs: dict[str, dict[str, TableOneRuns]] = field(default_factory=dict)
    curves: dict[str, dict[str, Fig6Curves]] = field(default_factory=dict)
    off_policy: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    def outcome_counts(self) -> dict[str, dict[str, RunOutcomes]]:
        """condition -> model -> runs converged (default reading) and on the intended policy."""
        return {
            c: {
                m: run_outcomes(
                    runs.steps_to_convergence[DEFAULT_CONVERGENCE_READING],
                    self.off_policy.get(c, {}).get(m),
                )
                for m, runs in models.items()
            }
            for c, models in self.table_runs.items()
        }

    def table(self) -> dict[str, dict[str, dict[str, float]]]:
        """Table I: condition -> model -> row -> the mean over runs (default readings)."""
        return {
            c: {m: runs.means() for m, runs in models.items()}
            for c, models in self.table_runs.items()
        }

    def alternatives(self) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
        """condition -> model -> row -> reading -> the mean over runs, for the rows the paper leaves undefined."""
        return {
            c: {
                m: {
                    "states": {k: float(np.mean(v)) for k, v in runs.states.items()},
                    "q_values": {k: float(np.mean(v)) for k, v in runs.q_values.items()},
                }
                for m, runs in models.items()
            }
            for c, models in self.table_runs.items()
        }

    def minutes_to_convergence(self) -> dict[str, dict[str, dict[str, dict[str, float | None]]]]:
        """condition -> model -> reading -> max modelled minutes over converged runs, and their count."""
        result: dict[str, dict[str, dict[str, dict[str, float | None]]]] = {}
        for c, models in self.table_runs.items():
            result[c] = {}
            for m, runs in models.items():
                result[c][m] = {}
                for reading, minutes in runs.minutes_to_convergence.items():
                    converged = ~np.isnan(minutes)
                    result[c][m][reading] = {
                        "max_minutes": round(float(np.max(minutes[converged])), 6)
                        if converged.any()
                        else None,
                        "converged_runs": int(converged.sum()),
                        "runs": len(minutes),
                    }
        return result

    def to_json(self) -> dict[str, object]:
        """``robot.json``: Table I's rows per condition and model, averaged over the runs,
        with the other readings of #states and #Q-values, the minutes to convergence, each
        row's definition and the paper's figures beside them."""
        return {
            "setup": {
                "orders": self.orders,
                "replicates_per_order": self.config.replicates,
                "presentations": PRESENTATIONS,
                "seed": self.config.seed,
                "take_picture": True,
                "readings": {
                    "states": DEFAULT_STATE_READING,
                    "q_values": DEFAULT_Q_VALUE_READING,
                    "convergence": DEFAULT_CONVERGENCE_READING,
                },
                "time_model": {
                    "seconds_per_step": PAPER_TIME_MODEL.seconds_per_step,
                    "seconds_per_guidance": PAPER_TIME_MODEL.seconds_per_guidance,
                },
            },
            "conditions": self.table(),
            "readings": self.alternatives(),
            "minutes_to_convergence": self.minutes_to_convergence(),
            "run_outcomes": {
                c: {m: counts.as_dict() for m, counts in models.items()}
                for c, models in self.outcome_counts().items()
            },
            "definitions": TABLE_ONE_DEFINITIONS,
            "paper": {
                "conditions": PAPER_TABLE_ONE,
                "reductions_percent": {
                    row: dict(zip(CONDITIONS, values, strict=True))
                    for row, values in PAPER_REDUCTIONS.items()
                },
                "minutes_to_convergence": {
                    c: {m: PAPER_CONVERGED_MINUTES[(c, m)] for m in ROBOT_MODELS}
                    for c in CONDITIONS
                },
            },
        }


def presentation_orders(seed: int, n_objects: int = 6, n_orders: int = N_ORDERS) -> list[list[int]]:
    """The fixed presentation orders, drawn once from the seed (random, as the paper's were)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x0DE5]))
    return [rng.permutation(n_objects).tolist() for _ in range(n_orders)]


class RobotProtocolStudy(Study[RobotConfig, RobotResult]):
    """Section V: both conditions for every model, guided when a state's recalled signal is missing or wrong."""

    name = "robot-protocol"
    summary = "the paper's robot protocol (Section V, Table I, Fig. 6), simulated"
    renderer = "svfb.report.studies:ROBOT_PROTOCOL"

    def __init__(self, config: RobotConfig) -> None:
        config.validate()
        super().__init__(config)

    @classmethod
    def from_budget(cls, runs: int, trials: int, seed: int) -> RobotProtocolStudy:
        """``runs`` spread over the four orders; a run's trials are the protocol's presentations."""
        return cls(RobotConfig(replicates=robot_replicates(runs), seed=seed))

    def total_runs(self) -> int:
        return N_ORDERS * self.config.replicates * len(self.config.models) * len(CONDITIONS)

    def run(self, progress: Progress | None = None) -> RobotResult:
        config = self.config
        orders = presentation_orders(config.seed)
        result = RobotResult(config, orders)
        teacher = TeacherConfig(guidance=GuidanceProtocol.NEW_OR_WRONG)
        small = make_sorting_task(condition=CONDITIONS[0], take_picture=True)
        compile_ahead(Experiment(small, make_learner(m), teacher) for m in config.models)
        for condition in CONDITIONS:
            task = make_sorting_task(condition=condition, take_picture=True)
            schedules = []
            for order in orders:
                objects = order * PRESENTATIONS[condition]
                schedule = [task.start_world(obj) for obj in objects]
                schedules += [schedule] * config.replicates
            starts = np.array(schedules, np.int32)
            result.metrics[condition] = {}
            result.table_runs[condition] = {}
            result.curves[condition] = {}
            result.off_policy[condition] = {}
            for model in config.models:
                experiment = Experiment(
                    task, make_learner(model), teacher, n_trials=starts.shape[1]
                )
                record = simulate(
                    experiment, len(starts), seed=config.seed, starts=starts, progress=progress
                )
                result.metrics[condition][model] = run_metrics(record, task.undesired)
                result.table_runs[condition][model] = table_one_runs(record, task, model)
                result.curves[condition][model] = fig6_curves(record)
                if record.off_policy_states is not None:
                    result.off_policy[condition][model] = record.off_policy_states
        return result


def fig6_curves(
    record: StepRecord, time_model: TeacherTimeModel = PAPER_TIME_MODEL, points: int = 400
) -> Fig6Curves:
    """Fig. 6's curves of a record, against steps and against the time model's minutes."""
    guided, negative = record.guidance >= 0, record.feedback < 0
    longest = float(time_model.training_minutes(record).max()) if record.n_runs else 0.0
    minutes = np.linspace(0.0, longest, points)
    return Fig6Curves(
        guidance_by_step=cumulative_by_step(record, guided),
        negative_feedback_by_step=cumulative_by_step(record, negative),
        minutes=minutes,
        guidance_by_minute=cumulative_by_minute(time_model, record, guided, minutes),
        negative_feedback_by_minute=cumulative_by_minute(time_model, record, negative, minutes),
    )


def robot_replicates(runs: int) -> int:
    """How many times each of the four orders is run for a budget of ``runs``."""
    return max(1, math.ceil(runs / N_ORDERS))


def _unknown_as_nan(off_policy: np.ndarray) -> np.ndarray:
    return np.where(off_policy < 0, np.nan, off_policy.astype(float))


def _nullable(values: np.ndarray) -> list[float | None]:
    return [
        None if np.isnan(v) else (int(v) if float(v).is_integer() else float(v)) for v in values
    ]
