"""The paper's two studies: the simulation of its Section IV and the robot protocol of Section V.

Each is a :class:`~svfb.studies.base.Study`: config -> runs -> a result holding the
per-run metrics and the curves the figures need, which turns into the JSON files
``svfb reproduce`` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from svfb.engine import Experiment, simulate
from svfb.errors import ConfigError
from svfb.learners import LEARNERS, make_learner
from svfb.metrics import RunMetrics, cumulative_by_step, run_metrics
from svfb.studies.base import Progress, Study
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig

SIMULATION_MODELS = ("q-learning", "svrl", "fb", "svfb")
ROBOT_MODELS = ("svfb", "fb")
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
    "training_time_minutes": "training time (mn)",
    "steps": "#steps",
    "feedback": "#feedback",
    "negative_feedback": "#negative feedback",
    "guidance": "#guidance",
    "states": "#states",
    "undesired_states": "#undesired states",
    "steps_in_undesired_states": "#steps in undesired states",
    "q_values": "#Q-values",
}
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


# --- Section IV: simulation ------------------------------------------------------------


@dataclass(frozen=True)
class SimulationConfig:
    """The paper's simulation: large condition without TakePicture, objects drawn uniformly."""

    runs: int = 100
    trials: int = 200
    seed: int = 0
    models: tuple[str, ...] = SIMULATION_MODELS

    def validate(self) -> None:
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
    config: SimulationConfig
    metrics: dict[str, RunMetrics] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        """``simulation.json``: per model, per-run lists (null where a run did not converge)."""
        models = {}
        for model, m in self.metrics.items():
            models[model] = {
                "steps_to_convergence": _nullable(m.steps_to_convergence),
                "teaching_signals": _nullable(m.teaching_signals),
                "feedback": _nullable(m.feedback),
                "guidance": _nullable(m.guidance),
            }
        return {
            "study": "simulation",
            "setup": {
                "condition": "large",
                "take_picture": False,
                "runs": self.config.runs,
                "trials": self.config.trials,
                "seed": self.config.seed,
            },
            **models,
        }


class SimulationStudy(Study[SimulationConfig, SimulationResult]):
    """Section IV: every model on the same seeds (paired runs)."""

    name = "simulation"
    summary = "the paper's simulation (Section IV, Fig. 5): steps and signals to convergence"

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
        for model in config.models:
            experiment = Experiment(task, make_learner(model), teacher, n_trials=config.trials)
            record = simulate(experiment, config.runs, seed=config.seed, progress=progress)
            result.metrics[model] = run_metrics(record, task.undesired)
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
class RobotResult:
    config: RobotConfig
    orders: list[list[int]]
    metrics: dict[str, dict[str, RunMetrics]] = field(default_factory=dict)
    guidance_curves: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    negative_feedback_curves: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    def table(self) -> dict[str, dict[str, dict[str, float]]]:
        return {
            c: {m: table_one(v) for m, v in models.items()} for c, models in self.metrics.items()
        }

    def to_json(self) -> dict[str, object]:
        """``robot.json``: Table I's rows per condition and model, averaged over the runs."""
        return {
            "study": "robot-protocol",
            "setup": {
                "orders": self.orders,
                "replicates_per_order": self.config.replicates,
                "presentations": PRESENTATIONS,
                "seed": self.config.seed,
                "take_picture": True,
            },
            "conditions": self.table(),
        }


def presentation_orders(seed: int, n_objects: int = 6, n_orders: int = N_ORDERS) -> list[list[int]]:
    """The fixed presentation orders, drawn once from the seed (random, as the paper's were)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x0DE5]))
    return [rng.permutation(n_objects).tolist() for _ in range(n_orders)]


class RobotProtocolStudy(Study[RobotConfig, RobotResult]):
    """Section V: both conditions for every model, guided when a state's recalled signal is missing or wrong."""

    name = "robot-protocol"
    summary = "the paper's robot protocol (Section V, Table I, Fig. 6), simulated"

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
        for condition in CONDITIONS:
            task = make_sorting_task(condition=condition, take_picture=True)
            schedules = []
            for order in orders:
                objects = order * PRESENTATIONS[condition]
                schedule = [task.start_world(obj) for obj in objects]
                schedules += [schedule] * config.replicates
            starts = np.array(schedules, np.int32)
            result.metrics[condition] = {}
            result.guidance_curves[condition] = {}
            result.negative_feedback_curves[condition] = {}
            for model in config.models:
                experiment = Experiment(
                    task, make_learner(model), teacher, n_trials=starts.shape[1]
                )
                record = simulate(
                    experiment, len(starts), seed=config.seed, starts=starts, progress=progress
                )
                result.metrics[condition][model] = run_metrics(record, task.undesired)
                result.guidance_curves[condition][model] = cumulative_by_step(
                    record, record.guidance >= 0
                )
                result.negative_feedback_curves[condition][model] = cumulative_by_step(
                    record, record.feedback < 0
                )
        return result


def robot_replicates(runs: int) -> int:
    """How many times each of the four orders is run for a budget of ``runs``."""
    return max(1, math.ceil(runs / N_ORDERS))


def _nullable(values: np.ndarray) -> list[float | None]:
    return [
        None if np.isnan(v) else (int(v) if float(v).is_integer() else float(v)) for v in values
    ]
