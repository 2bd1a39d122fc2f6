"""The teacher time model: the clock time a simulated robot protocol would take a person.

The paper reports training time in minutes (Table I, Fig. 6) and simulations count
steps; the model is ``seconds = seconds_per_step * steps + seconds_per_guidance *
guidance``, fitted by least squares to Table I. Human sessions keep their real clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from svfb.record import StepRecord

# Table I of the paper, per cell (condition, model): training time in minutes, steps,
# guidance signals, averaged over its four experiments.
PAPER_TRAINING_TIMES: dict[tuple[str, str], tuple[float, float, float]] = {
    ("small", "svfb"): (25.0, 135.0, 29.0),
    ("small", "fb"): (33.0, 235.0, 0.0),
    ("large", "svfb"): (31.0, 166.0, 50.0),
    ("large", "fb"): (67.0, 470.0, 0.0),
}


@dataclass(frozen=True)
class TeacherTimeModel:
    """Seconds a step takes, and the extra seconds a guidance signal adds to its step."""

    seconds_per_step: float
    seconds_per_guidance: float

    def step_seconds(self, record: StepRecord) -> np.ndarray:
        """``float [n_steps]``: the modelled duration of every step of the record."""
        guided = (record.guidance >= 0).astype(float)
        return self.seconds_per_step + self.seconds_per_guidance * guided

    def step_clock(self, record: StepRecord) -> np.ndarray:
        """``float [n_steps]``: seconds from the start of its run to the end of each step."""
        seconds = self.step_seconds(record)
        if record.n_steps == 0:
            return seconds
        total = np.cumsum(seconds)
        # Subtract the running total at each run's start so that every run starts at 0.
        run_starts = record.run_offsets[:-1]
        before = np.where(run_starts > 0, total[np.maximum(run_starts - 1, 0)], 0.0)
        lengths = np.diff(record.run_offsets)
        return total - np.repeat(before, lengths)

    def training_minutes(self, record: StepRecord) -> np.ndarray:
        """``float [R]``: the modelled training time of each run, in minutes."""
        run_of_step = np.repeat(np.arange(record.n_runs), np.diff(record.run_offsets))
        seconds = np.bincount(
            run_of_step, weights=self.step_seconds(record), minlength=record.n_runs
        )
        return seconds / 60.0

    def minutes(self, steps: float | np.ndarray, guidance: float | np.ndarray) -> np.ndarray:
        """Modelled minutes for given numbers of steps and guidance signals."""
        return (
            self.seconds_per_step * np.asarray(steps, float)
            + self.seconds_per_guidance * np.asarray(guidance, float)
        ) / 60.0


@dataclass(frozen=True)
class TimeModelFit:
    """A least-squares fit of the time model and how well it fits."""

    model: TeacherTimeModel
    observed_minutes: np.ndarray
    fitted_minutes: np.ndarray

    @property
    def residual_minutes(self) -> np.ndarray:
        """Observed minus fitted, per data point."""
        return self.observed_minutes - self.fitted_minutes

    @property
    def rms_minutes(self) -> float:
        return float(np.sqrt(np.mean(self.residual_minutes**2)))


def fit_teacher_time(
    minutes: np.ndarray | list[float],
    steps: np.ndarray | list[float],
    guidance: np.ndarray | list[float],
) -> TimeModelFit:
    """Least-squares ``60 * minutes ≈ a * steps + b * guidance`` (no intercept).

    Args:
        minutes: observed training times.
        steps: the steps of each observation.
        guidance: the guidance signals of each observation.
    """
    minutes, steps, guidance = (np.asarray(x, float) for x in (minutes, steps, guidance))
    if not minutes.shape == steps.shape == guidance.shape or minutes.ndim != 1:
        raise ValueError("minutes, steps and guidance must be 1-D and of one length")
    design = np.column_stack([steps, guidance])
    (per_step, per_guidance), *_ = np.linalg.lstsq(design, 60.0 * minutes, rcond=None)
    model = TeacherTimeModel(float(per_step), float(per_guidance))
    return TimeModelFit(model, minutes, model.minutes(steps, guidance))


def paper_time_fit() -> TimeModelFit:
    """The time model fitted to the paper's Table I (its four cells)."""
    minutes, steps, guidance = zip(*PAPER_TRAINING_TIMES.values(), strict=True)
    return fit_teacher_time(list(minutes), list(steps), list(guidance))


PAPER_TIME_MODEL = paper_time_fit().model
"""The default model: Table I's fit."""


def minutes_to_convergence(
    model: TeacherTimeModel, record: StepRecord, steps_to_convergence: np.ndarray
) -> np.ndarray:
    """``float [R]``: modelled minutes to the end of each run's convergence step; NaN where it never converged.

    Args:
        model: the time model.
        record: the step record.
        steps_to_convergence: each run's steps to convergence (NaN: never converged).
    """
    clock = model.step_clock(record)
    steps = np.asarray(steps_to_convergence, float)
    result = np.full(len(steps), np.nan)
    converged = ~np.isnan(steps)
    count = np.where(converged, steps, 0).astype(np.int64)
    last = record.run_offsets[:-1] + count - 1
    result[converged] = np.where(count[converged] > 0, clock[np.maximum(last[converged], 0)], 0.0)
    return result / 60.0


def cumulative_by_minute(
    model: TeacherTimeModel, record: StepRecord, flags: np.ndarray, grid: np.ndarray
) -> np.ndarray:
    """Mean over runs of the running count of ``flags`` at each modelled minute of ``grid``.

    A step counts from the minute it ends; a run that has ended keeps its final count.
    Fig. 6 drawn against minutes, as the paper draws it. Returns float ``[len(grid)]``.
    """
    minutes = model.step_clock(record) / 60.0
    grid = np.asarray(grid, float)
    total = np.zeros(len(grid))
    offsets = record.run_offsets
    for run in range(record.n_runs):
        begin, end = offsets[run], offsets[run + 1]
        running = np.cumsum(np.asarray(flags[begin:end], float))
        done = np.searchsorted(minutes[begin:end], grid, side="right")
        total += np.where(done > 0, running[np.maximum(done - 1, 0)], 0.0) if end > begin else 0.0
    return total / max(record.n_runs, 1)


def paper_time_fit_statement() -> str:
    """One sentence saying what the modelled minutes are: the fit's parameters and data."""
    fit = paper_time_fit()
    minutes = ", ".join(f"{m:.0f}" for m, _, _ in PAPER_TRAINING_TIMES.values())
    rms = float(np.sqrt(np.mean(np.square(fit.residual_minutes))))
    return (
        "Every minute of a simulated run is modelled, not measured: the teacher time model"
        " (svfb.teacher_time) has 2 parameters,"
        f" {fit.model.seconds_per_step:.2f} s a step and {fit.model.seconds_per_guidance:.2f} s"
        " more a step with a guidance signal, fitted by least squares (no intercept) to the"
        f" paper's {len(PAPER_TRAINING_TIMES)} training times (Table I: {minutes} min;"
        f" RMS residual {rms:.2f} min), so the training-time row agrees with the paper's"
        " largely by construction."
    )
