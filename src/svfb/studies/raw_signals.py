"""The raw-signals study: SVFB taught with drawn strokes, and with hand poses, that it grounds itself.

It compares symbolic SVFB (exact glyphs, the upper bound), SVFB with each grounding of
noisy strokes, and FB (feedback only, the lower bound) on the paper's simulation (large
sorting condition without TakePicture), at a sweep of drawing-noise levels, each with
its signal quality (nearest-neighbour accuracy given true meanings). Symbolic SVFB and
FB come from the compiled engine; the stroke runs are stepped in Python with the same
learner code, which is checked to reproduce the engine's symbolic runs exactly.

Hand poses (the posing teacher, :mod:`svfb.signals.posing_teacher`) are compared at
matched signal quality: for each drawing-noise level, the posing-noise level (of the
grid ``pose_levels``) whose quality, by the same estimator with the same number of
sessions and signals per action, is nearest the strokes' own; those pose runs are
reported beside the strokes of that level (conditions ``poses-<grounding>``).

``n_signals`` is sized as ``max_gestures`` (default 64): the learner's Teaching Model gets
that many rows, unused rows change nothing, and a grounding that would need more stops
with a one-line :class:`svfb.errors.SignalError` naming the cap.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context

import numpy as np

from svfb.engine import Experiment, deal_runs, simulate
from svfb.errors import ConfigError
from svfb.learners import make_learner
from svfb.learning_curve import correct_share, steps_to_settled
from svfb.metrics import RunMetrics, run_metrics
from svfb.record import StepRecord
from svfb.signals.drawing_teacher import DrawingNoise, DrawingTeacher
from svfb.signals.grounded_run import CHECKPOINTS, GroundedRun, concatenate_records, grounded_run
from svfb.signals.grounding import FeedbackGrounding, OnlineClustering
from svfb.signals.hand_poses import HandPoseKind
from svfb.signals.kinds import GlyphKind, SignalKind
from svfb.signals.posing_teacher import PosingNoise, PosingTeacher
from svfb.signals.quality import nearest_neighbour_accuracy
from svfb.signals.strokes import StrokeKind
from svfb.stats import bootstrap_ci, summarize
from svfb.studies.base import Study
from svfb.tasks.finite import FiniteTask
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig, plan_intended_actions

GROUNDINGS = ("clustering", "feedback", "feedback-denoised")
"""The stroke conditions: online clustering and feedback-informed grounding over
:class:`StrokeKind`'s default comparison, and feedback-informed grounding over
:meth:`StrokeKind.denoised` (smoothed strokes)."""
POSE_GROUNDINGS = ("clustering", "feedback")
"""The groundings hand poses are run with: the denoised comparison smooths a stroke's path,
which a hand pose does not have."""
POSES = "poses-"
"""The prefix of a hand-pose condition's name: ``poses-feedback``, ``poses-clustering``."""
POSE_LEVELS = tuple(k / 4 for k in range(33))
"""Posing-noise levels searched for each drawing-noise level's quality: 0 to 8 by 0.25."""
_POSE_STREAM = 0x9053
"""Added to a pose teacher's seed, so its draws never share a stream with a stroke teacher's."""


@dataclass(frozen=True)
class RawSignalsConfig:
    """Settings of the raw-signals study."""

    runs: int = 100
    """Runs per condition."""
    trials: int = 200
    """Trials per run."""
    seed: int = 0
    """The seed every run's randomness comes from."""
    noise_levels: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 3.5, 4.25, 5.0)
    """Drawing-noise levels swept: each knob of DrawingNoise is scaled by the level."""
    default_noise: float = 3.0
    """The level the targets are judged at: where drawing is realistic, about 90% 1-NN
    accuracy with 50 strokes per action (DrawingNoise's defaults are level 1)."""
    sloppy_noise: float = 4.25
    """A sloppier level (about 75% with 50 strokes per action), where the grounding should
    still need fewer teaching signals than FB."""
    groundings: tuple[str, ...] = GROUNDINGS
    """Groundings compared: clustering, feedback, feedback-denoised."""
    synonyms: int = 1
    """Shapes the teacher uses per action (2: every action has two drawings)."""
    clustering_threshold: float = 0.45
    """Online clustering: the farthest a stroke may be from a known gesture to join it."""
    feedback_threshold: float = 0.5
    """Feedback-informed grounding: the same, for reading a new stroke."""
    merge_threshold: float = 1.2
    """Feedback-informed grounding: how near two gestures of one meaning must be to merge."""
    feedback_reading: str = "nearest"
    """Feedback-informed grounding: how a new stroke is read (nearest, evidence)."""
    max_gestures: int = 64
    """The learner's Teaching Model rows: the most gestures a run may find."""
    quality_sessions: int = 20
    """Simulated sessions whose strokes estimate each level's signal quality."""
    quality_strokes_per_action: int = 5
    """Strokes per action in each such session (about what one run draws)."""
    quality_many_sessions: int = 4
    """Sessions for the second estimate of signal quality, with many strokes per action."""
    quality_many_strokes_per_action: int = 50
    """Strokes per action in each session of the second estimate."""
    check_runs: int = 10
    """Runs stepped in Python with exact glyphs to check them against the engine."""
    workers: int = 2
    """Processes the stroke runs are spread over (results do not depend on it)."""
    hand_poses: bool = True
    """Also run hand poses, at the posing noise whose quality matches each stroke level."""
    pose_levels: tuple[float, ...] = POSE_LEVELS
    """The posing-noise levels searched for the match (PosingNoise's defaults are level 1)."""
    # The pose thresholds come from the rule of svfb.signals.thresholds, the one that gives
    # back the stroke thresholds above (0.450, 0.499, 1.194 against 0.45, 0.5, 1.2): the
    # strokes' quantiles of between-meaning distances, applied to the poses' own distances.
    # tests/signals/test_thresholds.py recomputes them.
    pose_clustering_threshold: float = 0.83
    """Online clustering of hand poses: as clustering_threshold, by the thresholds rule."""
    pose_feedback_threshold: float = 0.87
    """Feedback-informed grounding of hand poses: as feedback_threshold, by the rule."""
    pose_merge_threshold: float = 1.66
    """Feedback-informed grounding of hand poses: as merge_threshold, by the rule."""
    pose_max_threshold: float = 1.66
    """Feedback-informed grounding of hand poses: the widest its adaptive reading distance
    may become (the strokes keep FeedbackGrounding's 1.2), by the rule."""

    def validate(self) -> None:
        if self.runs < 1 or self.trials < 1:
            raise ConfigError("runs and trials must be at least 1")
        if not self.noise_levels or any(not level >= 0 for level in self.noise_levels):
            raise ConfigError("noise_levels must be one or more non-negative numbers")
        for name in ("default_noise", "sloppy_noise"):
            if getattr(self, name) not in self.noise_levels:
                raise ConfigError(f"{name} {getattr(self, name)} is not among noise_levels")
        unknown = set(self.groundings) - set(GROUNDINGS)
        if unknown or not self.groundings:
            raise ConfigError(f"groundings must be among {', '.join(GROUNDINGS)}")
        if self.synonyms < 1 or self.max_gestures < 1 or self.workers < 1:
            raise ConfigError("synonyms, max_gestures and workers must be at least 1")
        if (
            min(
                self.quality_sessions,
                self.quality_strokes_per_action,
                self.quality_many_sessions,
                self.quality_many_strokes_per_action,
            )
            < 1
        ):
            raise ConfigError(
                "the quality sessions and their strokes per action must be at least 1"
            )
        if self.check_runs < 0:
            raise ConfigError("check_runs must be non-negative")
        for name in (
            "clustering_threshold",
            "feedback_threshold",
            "merge_threshold",
            "pose_clustering_threshold",
            "pose_feedback_threshold",
            "pose_merge_threshold",
            "pose_max_threshold",
        ):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
        if self.hand_poses and (
            not self.pose_levels or any(not level >= 0 for level in self.pose_levels)
        ):
            raise ConfigError("pose_levels must be one or more non-negative numbers")


@dataclass(frozen=True)
class ConditionResult:
    """One learner-and-signals condition at one noise level (None: no strokes)."""

    condition: str  # "symbolic", "fb", or a grounding's name
    noise: float | None
    quality: float | None  # 1-NN accuracy, quality_strokes_per_action per action
    converged_share: float
    steps: dict
    settled_steps: dict  # steps to convergence, forgiving isolated slips (svfb.learning_curve)
    correct_share: dict  # share of each run's trials done right
    teaching_signals: dict
    guidance: dict
    feedback: dict
    ari_by_strokes: dict[int, float] = field(default_factory=dict)  # mean over runs reaching it
    gestures_by_strokes: dict[int, list[float]] = field(default_factory=dict)  # [found, used] means
    final_ari: float | None = None
    gestures_found: float | None = None  # mean over runs
    gestures_used: float | None = None
    regroundings: float | None = None
    quality_many: float | None = None  # 1-NN accuracy, quality_many_strokes_per_action per action
    matched_noise: float | None = None  # hand poses: the drawing noise whose quality this matches


@dataclass(frozen=True)
class RawSignalsResult:
    """What the study found."""

    config: RawSignalsConfig
    quality: dict[float, dict]  # noise level -> {"accuracy", "ci95", "accuracy_many", "ci95_many"}
    conditions: list[ConditionResult]
    runner_matches_engine: bool
    targets: dict
    breakdown: dict[str, dict]
    seconds: float
    pose_quality: dict[float, dict] = field(default_factory=dict)  # posing noise -> as quality
    pose_matches: dict[float, dict] = field(default_factory=dict)  # drawing noise -> its match
    pose_curve: dict[float, float] = field(default_factory=dict)  # posing noise -> accuracy

    def condition(self, name: str, noise: float | None = None) -> ConditionResult:
        for c in self.conditions:
            if c.condition == name and c.noise == noise:
                return c
        raise KeyError((name, noise))

    def matched(self, grounding: str, drawing_noise: float) -> ConditionResult:
        """The hand-pose condition of ``grounding`` matched to the strokes at ``drawing_noise``."""
        for c in self.conditions:
            if c.condition == POSES + grounding and c.matched_noise == drawing_noise:
                return c
        raise KeyError((POSES + grounding, drawing_noise))

    def to_json(self) -> dict:
        """A JSON-ready dict of everything above."""
        return {
            "config": asdict(self.config),
            "quality": {str(k): v for k, v in self.quality.items()},
            "conditions": [
                {
                    **asdict(c),
                    "ari_by_strokes": {str(k): v for k, v in c.ari_by_strokes.items()},
                    "gestures_by_strokes": {str(k): v for k, v in c.gestures_by_strokes.items()},
                }
                for c in self.conditions
            ],
            "runner_matches_engine": self.runner_matches_engine,
            "targets": self.targets,
            "breakdown": self.breakdown,
            "seconds": self.seconds,
            **(
                {
                    "pose_quality": {str(k): v for k, v in self.pose_quality.items()},
                    "pose_matches": {str(k): v for k, v in self.pose_matches.items()},
                    "pose_curve": {str(k): v for k, v in self.pose_curve.items()},
                }
                if self.config.hand_poses
                else {}
            ),
        }


def study_task() -> FiniteTask:
    """The paper's simulation task: the large sorting condition without TakePicture."""
    return make_sorting_task(condition="large", take_picture=False)


def _teacher_rng(seed: int, run: int, noise: float, poses: bool = False) -> np.random.Generator:
    # The shape assignment is drawn first, so a run has the same shapes at every level.
    if poses:
        return np.random.default_rng([seed, run, round(noise * 1000), _POSE_STREAM])
    return np.random.default_rng([seed, run, round(noise * 1000)])


def pose_groundings(config: RawSignalsConfig) -> list[str]:
    """The study's groundings that hand poses are run with (:data:`POSE_GROUNDINGS`)."""
    return [g for g in config.groundings if g in POSE_GROUNDINGS]


def _kind(poses: bool, name: str = "") -> SignalKind:
    if poses:
        return HandPoseKind()
    return StrokeKind.denoised() if name == "feedback-denoised" else StrokeKind()


def _teacher(
    config: RawSignalsConfig, n_actions: int, rng: np.random.Generator, noise: float, poses: bool
) -> DrawingTeacher | PosingTeacher:
    if poses:
        return PosingTeacher(n_actions, rng, PosingNoise().at_level(noise), config.synonyms)
    return DrawingTeacher(n_actions, rng, DrawingNoise().at_level(noise), config.synonyms)


def _make_grounding(
    config: RawSignalsConfig, name: str, n_actions: int, poses: bool = False
) -> OnlineClustering:
    # Each kind its own thresholds, by one rule (svfb.signals.thresholds): a distance of
    # 0.45 between strokes and between hand poses admits different shares of pairs of
    # different meanings, though both are RMS distances of normalised points.
    kind = _kind(poses, name)
    if name == "clustering":
        threshold = config.pose_clustering_threshold if poses else config.clustering_threshold
        return OnlineClustering(kind, threshold, config.max_gestures)
    if poses:
        return FeedbackGrounding(
            kind,
            n_actions,
            config.pose_feedback_threshold,
            config.pose_merge_threshold,
            config.max_gestures,
            max_threshold=config.pose_max_threshold,
            reading=config.feedback_reading,
        )
    return FeedbackGrounding(
        kind,
        n_actions,
        config.feedback_threshold,
        config.merge_threshold,
        config.max_gestures,
        reading=config.feedback_reading,
    )


def _stroke_runs(job: tuple[RawSignalsConfig, str, float, int, int, bool]) -> list[GroundedRun]:
    """Runs ``first..last-1`` of one grounding at one noise level (a worker's unit of work),
    of strokes or, with ``poses``, of hand poses."""
    config, name, noise, first, last, poses = job
    task = study_task()
    intended = plan_intended_actions(task)
    setup = deal_runs(task, TeacherConfig(), last, config.trials, config.seed)
    done = []
    for run in range(first, last):
        rng = _teacher_rng(config.seed, run, noise, poses)
        teacher = _teacher(config, task.n_actions, rng, noise, poses)
        grounding = _make_grounding(config, name, task.n_actions, poses)
        done.append(
            grounded_run(
                task,
                intended,
                setup.starts[run],
                setup.streams[run : run + 1],
                grounding,
                teacher.draw_for,
                config.trials,
            )
        )
    return done


def _glyph_hand(table: np.ndarray) -> Callable[[int], tuple[int, str]]:
    """The symbolic teacher's hand: the glyph the engine's signal table gives each action."""

    def press(action: int) -> tuple[int, str]:
        return int(table[action, 0]), str(action)

    return press


def symbolic_runs_match_engine(
    task: FiniteTask, record: StepRecord, n_runs: int, n_trials: int, seed: int
) -> bool:
    """Whether the Python-stepped run with exact glyphs repeats the engine's first runs."""
    if n_runs == 0:
        return True
    setup = deal_runs(task, TeacherConfig(), n_runs, n_trials, seed)
    intended = plan_intended_actions(task)
    for run in range(n_runs):
        table = setup.signal_tables[run]
        grounding = OnlineClustering(GlyphKind(int(table.max()) + 1), max_gestures=64)
        mine = grounded_run(
            task,
            intended,
            setup.starts[run],
            setup.streams[run : run + 1],
            grounding,
            _glyph_hand(table),
            n_trials,
        ).record
        theirs = record.run(run)
        for name in ("state", "action", "feedback", "outcome", "trial", "recalled"):
            ours = getattr(mine, name)
            if name == "recalled":  # glyph numbers differ; whether one is recalled does not
                ours, other = ours >= 0, theirs[name] >= 0
            else:
                other = theirs[name]
            if not np.array_equal(ours, other):
                return False
        if not np.array_equal(mine.guidance >= 0, theirs["guidance"] >= 0):
            return False
    return True


def signal_quality(
    config: RawSignalsConfig, noise: float, n_actions: int, poses: bool = False
) -> dict:
    """Leave-one-out 1-nearest-neighbour accuracy given true meanings, over simulated
    sessions of strokes (or hand poses): with about a run's signals per action
    ("accuracy") and with many ("accuracy_many"), each with a bootstrap 95% CI over
    sessions. The estimator compares strokes with :class:`StrokeKind`'s defaults; where
    the denoised grounding is studied, the same sessions compared as it compares them are
    given too (``..._denoised``)."""
    kinds: list[SignalKind] = [_kind(poses)]
    if not poses and "feedback-denoised" in config.groundings:
        kinds.append(StrokeKind.denoised())
    few = _run_sized_quality(config, noise, n_actions, poses, kinds)
    many = _nearest_neighbour_quality(
        config,
        noise,
        n_actions,
        config.quality_many_sessions,
        config.quality_many_strokes_per_action,
        500_000,
        poses,
        kinds,
    )
    quality = {
        "accuracy": few[0][0],
        "ci95": few[0][1],
        "accuracy_many": many[0][0],
        "ci95_many": many[0][1],
    }
    if len(kinds) > 1:
        quality |= {
            "accuracy_denoised": few[1][0],
            "ci95_denoised": few[1][1],
            "accuracy_many_denoised": many[1][0],
            "ci95_many_denoised": many[1][1],
        }
    return quality


def _run_sized_quality(
    config: RawSignalsConfig,
    noise: float,
    n_actions: int,
    poses: bool,
    kinds: list[SignalKind] | None = None,
) -> list[tuple[float, list[float]]]:
    return _nearest_neighbour_quality(
        config,
        noise,
        n_actions,
        config.quality_sessions,
        config.quality_strokes_per_action,
        0,
        poses,
        kinds or [_kind(poses)],
    )


def match_pose_levels(
    config: RawSignalsConfig, quality: dict[float, dict], n_actions: int
) -> tuple[dict[float, dict], dict[float, dict], dict[float, float]]:
    """For each drawing-noise level, the posing-noise level whose run-sized quality
    ("accuracy", the same estimator, sessions and signals per action) is nearest the
    strokes' (the lower level on a tie), with the whole searched curve.

    Returns (posing level -> quality of the matched levels, as :func:`signal_quality`),
    (drawing level -> {"pose_noise", "stroke_quality", "pose_quality"}), and the searched
    curve (posing level -> run-sized accuracy).
    """
    curve = {
        level: _run_sized_quality(config, level, n_actions, True)[0][0]
        for level in sorted(config.pose_levels)
    }
    matches: dict[float, dict] = {}
    for noise, stroke in quality.items():
        target = stroke["accuracy"]
        level = min(curve, key=lambda lv: (abs(curve[lv] - target), lv))
        matches[noise] = {
            "pose_noise": level,
            "stroke_quality": target,
            "pose_quality": curve[level],
        }
    levels = sorted({m["pose_noise"] for m in matches.values()})
    return {lv: signal_quality(config, lv, n_actions, True) for lv in levels}, matches, curve


def _nearest_neighbour_quality(
    config: RawSignalsConfig,
    noise: float,
    n_actions: int,
    sessions: int,
    per_action: int,
    first_session: int,
    poses: bool,
    kinds: list[SignalKind],
) -> list[tuple[float, list[float]]]:
    """(mean accuracy, its bootstrap 95% CI) for each kind, over the same sessions."""
    accuracies: list[list[float]] = [[] for _ in kinds]
    for session in range(first_session, first_session + sessions):
        seed = [config.seed, 1_000_000 + session, round(noise * 1000)]
        rng = np.random.default_rng([*seed, _POSE_STREAM] if poses else seed)
        teacher = _teacher(config, n_actions, rng, noise, poses)
        meanings = np.tile(np.arange(n_actions), per_action)
        strokes = [teacher.draw_for(int(a))[0] for a in meanings]
        for kind, found in zip(kinds, accuracies, strict=True):
            features = np.array([kind.features(stroke) for stroke in strokes])
            found.append(nearest_neighbour_accuracy(kind, features, meanings))
    out = []
    for found in accuracies:
        values = np.array(found)
        low, high = bootstrap_ci(values, np.mean, np.random.default_rng(config.seed))
        out.append((float(values.mean()), [low, high]))
    return out


def _summaries(metrics: RunMetrics, record: StepRecord, seed: int) -> dict:
    return {
        "converged_share": float(np.mean(metrics.converged)),
        "steps": summarize(metrics.steps_to_convergence, seed=seed).as_dict(),
        "settled_steps": summarize(steps_to_settled(record), seed=seed).as_dict(),
        "correct_share": summarize(correct_share(record), seed=seed).as_dict(),
        "teaching_signals": summarize(metrics.teaching_signals, seed=seed).as_dict(),
        "guidance": summarize(metrics.guidance, seed=seed).as_dict(),
        "feedback": summarize(metrics.feedback, seed=seed).as_dict(),
    }


def _grounded_condition(
    name: str,
    noise: float,
    quality: dict,
    runs: list[GroundedRun],
    task: FiniteTask,
    seed: int,
    matched_noise: float | None = None,
) -> ConditionResult:
    record = concatenate_records([r.record for r in runs])
    ari: dict[int, float] = {}
    gestures: dict[int, list[float]] = {}
    for k in CHECKPOINTS:
        reached = [r.ari_at[k] for r in runs if k in r.ari_at]
        if len(reached) >= max(1, len(runs) // 2):  # a mean over most runs, not a few
            ari[k] = float(np.mean(reached))
            counts = np.array([r.gestures_at[k] for r in runs if k in r.gestures_at], float)
            gestures[k] = [float(counts[:, 0].mean()), float(counts[:, 1].mean())]
    return ConditionResult(
        condition=name,
        noise=noise,
        quality=quality["accuracy"],
        quality_many=quality["accuracy_many"],
        **_summaries(run_metrics(record, task.undesired), record, seed),
        ari_by_strokes=ari,
        gestures_by_strokes=gestures,
        final_ari=float(np.mean([r.final_ari for r in runs])),
        gestures_found=float(np.mean([r.gestures_found for r in runs])),
        gestures_used=float(np.mean([r.gestures_used for r in runs])),
        regroundings=float(np.mean([r.regroundings for r in runs])),
        matched_noise=matched_noise,
    )


def _ratio(value: float | None, bound: float) -> float | None:
    if value is None or not 0.0 < bound < float("inf"):
        return None
    return value / bound


def _meets(condition: ConditionResult, symbolic: ConditionResult, fb: ConditionResult) -> dict:
    steps, best_steps = condition.steps["median"], symbolic.steps["median"]
    signals, fb_signals = condition.teaching_signals["median"], fb.teaching_signals["median"]
    # A bound that did not converge (too few trials) leaves nothing to be within: infinite.
    best_steps = float("inf") if best_steps is None else best_steps
    fb_signals = float("inf") if fb_signals is None else fb_signals
    return {
        "every_run_converges": condition.converged_share == 1.0,
        "steps_ratio_to_symbolic": _ratio(steps, best_steps),
        "steps_within_1.5x_symbolic": steps is not None and steps <= 1.5 * best_steps,
        "signals_ratio_to_fb": _ratio(signals, fb_signals),
        "signals_at_most_half_fb": signals is not None and signals <= 0.5 * fb_signals,
    }


def _verdicts(
    config: RawSignalsConfig,
    conditions: list[ConditionResult],
    symbolic: ConditionResult,
    fb: ConditionResult,
) -> tuple[dict, dict]:
    """Each grounding's targets (at the default and the sloppy noise) and where it breaks
    down; a hand-pose grounding's at the posing noise matched to those drawing levels."""
    targets: dict[str, dict] = {}
    breakdown = {}
    fb_signals = fb.teaching_signals["median"] or np.inf
    poses = [POSES + g for g in pose_groundings(config)] if config.hand_poses else []
    for name in (*config.groundings, *poses):
        at = {_drawing_noise(c): c for c in conditions if c.condition == name}
        mine = [at[level] for level in sorted(at)]
        sloppy = at[config.sloppy_noise]
        sloppy_signals = sloppy.teaching_signals["median"]
        # A hand-pose grounding's posing noise of each match, beside the drawing noise.
        matched = (
            {"pose_noise": at[config.default_noise].noise, "sloppy_pose_noise": sloppy.noise}
            if name in poses
            else {}
        )
        targets[name] = {
            **matched,
            **_meets(at[config.default_noise], symbolic, fb),
            "noise": config.default_noise,
            "quality": at[config.default_noise].quality,
            "quality_many": at[config.default_noise].quality_many,
            "sloppy": {
                "noise": config.sloppy_noise,
                "quality": sloppy.quality,
                "quality_many": sloppy.quality_many,
                "signals_ratio_to_fb": _ratio(sloppy_signals, fb_signals),
                "fewer_signals_than_fb": sloppy_signals is not None and sloppy_signals < fb_signals,
            },
        }
        breakdown[name] = _breakdown(mine, symbolic, fb, fb_signals)
    return targets, breakdown


def _drawing_noise(condition: ConditionResult) -> float:
    """The drawing-noise level a grounded condition stands at: its own, or its match's."""
    noise = condition.noise if condition.matched_noise is None else condition.matched_noise
    assert noise is not None, "a grounded condition has a noise level"
    return noise


def _breakdown(
    mine: list[ConditionResult], symbolic: ConditionResult, fb: ConditionResult, fb_signals: float
) -> dict:
    holds, breaks = None, None
    for c in mine:
        verdict = _meets(c, symbolic, fb)
        failed = [
            k
            for k in (
                "every_run_converges",
                "steps_within_1.5x_symbolic",
                "signals_at_most_half_fb",
            )
            if not verdict[k]
        ]
        if failed and breaks is None:
            breaks = {"noise": c.noise, "quality": c.quality, "fails": failed}
        if not failed and breaks is None:
            holds = {"noise": c.noise, "quality": c.quality}
    no_better = next(
        (
            {"noise": c.noise, "quality": c.quality}
            for c in mine
            if c.teaching_signals["median"] is None or c.teaching_signals["median"] >= fb_signals
        ),
        None,
    )
    return {"holds_up_to": holds, "breaks_at": breaks, "no_better_than_fb_at": no_better}


def run_raw_signals(
    config: RawSignalsConfig = RawSignalsConfig(),
    progress: Callable[[int], None] | None = None,
    on_start: Callable[[int], None] | None = None,
) -> RawSignalsResult:
    """Run the study.

    Args:
        config: its settings.
        progress: called with the number of runs just finished.
        on_start: called once with the total number of runs.
    """
    config.validate()
    started = time.perf_counter()
    task = study_task()
    levels = tuple(sorted(config.noise_levels))
    stroke_cells = [(name, noise) for noise in levels for name in config.groundings]
    if on_start is not None:
        on_start(_total_runs(config))

    # The upper bound gives exact glyphs with as many synonyms as the drawing teacher.
    symbolic_teacher = TeacherConfig(synonyms=config.synonyms)
    symbolic_record = simulate(
        Experiment(task, make_learner("svfb"), symbolic_teacher, n_trials=config.trials),
        config.runs,
        seed=config.seed,
    )
    if progress is not None:
        progress(config.runs)
    fb_record = simulate(
        Experiment(task, make_learner("fb"), n_trials=config.trials), config.runs, seed=config.seed
    )
    if progress is not None:
        progress(config.runs)
    symbolic = ConditionResult(
        "symbolic",
        None,
        None,
        **_summaries(run_metrics(symbolic_record, task.undesired), symbolic_record, config.seed),
    )
    fb = ConditionResult(
        "fb",
        None,
        None,
        **_summaries(run_metrics(fb_record, task.undesired), fb_record, config.seed),
    )
    checked = min(config.check_runs, config.runs)
    # The check replays one glyph per action: the engine's synonym draws are its own.
    check_record = (
        symbolic_record
        if config.synonyms == 1
        else simulate(
            Experiment(task, make_learner("svfb"), n_trials=config.trials),
            max(checked, 1),
            seed=config.seed,
        )
    )
    matches = symbolic_runs_match_engine(task, check_record, checked, config.trials, config.seed)
    quality = {noise: signal_quality(config, noise, task.n_actions) for noise in levels}
    pose_quality: dict[float, dict] = {}
    pose_matches: dict[float, dict] = {}
    pose_curve: dict[float, float] = {}
    if config.hand_poses:
        pose_quality, pose_matches, pose_curve = match_pose_levels(config, quality, task.n_actions)
    # Each posing level is run once, however many drawing levels it matches.
    pose_cells = [(name, level) for level in pose_quality for name in pose_groundings(config)]
    matched_by = {
        level: sum(m["pose_noise"] == level for m in pose_matches.values())
        for level in pose_quality
    }

    chunk = max(1, -(-config.runs // (4 * config.workers)))
    jobs = [
        (config, name, noise, lo, min(lo + chunk, config.runs), poses)
        for cells, poses in ((stroke_cells, False), (pose_cells, True))
        for name, noise in cells
        for lo in range(0, config.runs, chunk)
    ]
    results: dict[tuple[str, float, bool], list[GroundedRun]] = {
        (name, noise, poses): []
        for cells, poses in ((stroke_cells, False), (pose_cells, True))
        for name, noise in cells
    }

    def collect(job: tuple, runs: list[GroundedRun]) -> None:
        name, noise, poses = job[1], job[2], job[5]
        results[(name, noise, poses)].extend(runs)  # jobs finish in order: runs stay in order
        if progress is not None:
            progress(len(runs) * (matched_by[noise] if poses else 1))

    if config.workers == 1:
        for job in jobs:
            collect(job, _stroke_runs(job))
    else:
        workers = min(config.workers, os.cpu_count() or 1)
        # fork, not spawn: spawn re-imports the caller's main module, which a script
        # without a main guard cannot survive; the workers share no threads or locks.
        with ProcessPoolExecutor(workers, mp_context=get_context("fork")) as pool:
            for job, runs in zip(jobs, pool.map(_stroke_runs, jobs), strict=True):
                collect(job, runs)

    conditions = [symbolic, fb]
    for name, noise in stroke_cells:
        conditions.append(
            _grounded_condition(
                name, noise, quality[noise], results[(name, noise, False)], task, config.seed
            )
        )
    for noise, match in pose_matches.items():
        level = match["pose_noise"]
        for name in pose_groundings(config):
            conditions.append(
                _grounded_condition(
                    POSES + name,
                    level,
                    pose_quality[level],
                    results[(name, level, True)],
                    task,
                    config.seed,
                    matched_noise=noise,
                )
            )
    targets, breakdown = _verdicts(config, conditions, symbolic, fb)
    return RawSignalsResult(
        config=config,
        quality=quality,
        conditions=conditions,
        runner_matches_engine=matches,
        targets=targets,
        breakdown=breakdown,
        seconds=round(time.perf_counter() - started, 2),
        pose_quality=pose_quality,
        pose_matches=pose_matches,
        pose_curve=pose_curve,
    )


def _total_runs(config: RawSignalsConfig) -> int:
    """Symbolic SVFB and FB, then every grounding at every noise level (for strokes, and
    for hand poses matched to each)."""
    per_level = len(config.groundings) + (len(pose_groundings(config)) if config.hand_poses else 0)
    return config.runs * (2 + len(config.noise_levels) * per_level)


def run_with_progress(config: RawSignalsConfig = RawSignalsConfig()) -> RawSignalsResult:
    """:func:`run_raw_signals` with a rich progress bar counting runs."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("study raw-signals"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
    ) as bar:
        job = bar.add_task("raw-signals", total=None)
        return run_raw_signals(
            config,
            progress=lambda n: bar.advance(job, n),
            on_start=lambda total: bar.update(job, total=total),
        )


class RawSignalsStudy(Study[RawSignalsConfig, RawSignalsResult]):
    """Drawn gestures and hand poses: SVFB with each grounding against symbolic SVFB and FB,
    by signal quality."""

    name = "raw-signals"
    summary = (
        "drawn gestures and hand poses grounded from feedback: SVFB with each grounding"
        " against symbolic SVFB and FB, by signal quality"
    )
    renderer = "svfb.report.studies:RAW_SIGNALS"

    @classmethod
    def from_budget(cls, runs: int, trials: int, seed: int) -> RawSignalsStudy:
        return cls(RawSignalsConfig(runs=runs, trials=trials, seed=seed))

    def total_runs(self) -> int:
        return _total_runs(self.config)

    def run(self, progress: Callable[[int], None] | None = None) -> RawSignalsResult:
        return run_raw_signals(self.config, progress=progress)
