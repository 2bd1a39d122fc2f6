"""The simulated posing teacher: seeded, distinct gestures, poses the robot grounds; head traces."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.engine import deal_runs
from svfb.errors import ConfigError
from svfb.signals import FeedbackGrounding, OnlineClustering
from svfb.signals.grounded_run import grounded_run
from svfb.signals.hand_poses import HandPoseKind
from svfb.signals.posing_teacher import (
    GESTURES,
    NOSE_DEPTH,
    HeadNoise,
    PosingNoise,
    PosingTeacher,
    gesture_name,
    head_trace,
)
from svfb.signals.quality import nearest_neighbour_accuracy
from svfb.teacher import TeacherConfig, plan_intended_actions


def test_the_library_has_twenty_mutually_distinct_gestures():
    """Five one-hand states and fifteen unordered pairs (a two-hand pose is its own mirror)."""
    assert len(GESTURES) == 20 and len(set(GESTURES)) == 20
    kind = HandPoseKind()
    teacher = PosingTeacher(1, np.random.default_rng(0), PosingNoise().at_level(0.0))
    features = np.array([kind.features(teacher.pose(g)) for g in GESTURES])
    for i, f in enumerate(features):
        d = kind.distances(f, features)
        d[i] = np.inf
        # Two-hand poses differing in one hand are that hand's distance over sqrt(2).
        assert d.min() > 0.85, gesture_name(GESTURES[i])


def test_the_same_seed_gives_the_same_poses_and_another_seed_others():
    def poses(seed):
        teacher = PosingTeacher(8, np.random.default_rng(seed))
        return teacher.gesture_of, [teacher.draw_for(a % 8)[0].to_json() for a in range(20)]

    assert poses(3) == poses(3)
    assert poses(3) != poses(4)


def test_the_teacher_deals_distinct_gestures_and_synonyms():
    teacher = PosingTeacher(9, np.random.default_rng(0), synonyms=2)
    dealt = [g for pair in teacher.gesture_of for g in pair]
    assert len(set(dealt)) == 18 and set(dealt) <= set(GESTURES)
    shown = {teacher.draw_for(4)[1] for _ in range(40)}
    assert shown == {gesture_name(g) for g in teacher.gesture_of[4]}
    with pytest.raises(ConfigError, match="need 27 gestures"):
        PosingTeacher(9, np.random.default_rng(0), synonyms=3)


def test_noise_levels_scale_every_knob_but_tracking():
    level = PosingNoise().at_level(2.0)
    assert level.turn == pytest.approx(16.0) and level.jitter == pytest.approx(0.06)
    assert level.tracking == PosingNoise().tracking
    clean = PosingNoise().at_level(0.0)
    assert clean.turn == clean.bend == clean.jitter == clean.sloppy == 0.0
    with pytest.raises(ConfigError):
        PosingNoise().at_level(-1.0)
    with pytest.raises(ConfigError):
        PosingTeacher(3, np.random.default_rng(0), PosingNoise(sloppy=2.0))


def quality(level: float, seed: int) -> float:
    teacher = PosingTeacher(8, np.random.default_rng(seed), PosingNoise().at_level(level))
    kind = HandPoseKind()
    labels = np.repeat(np.arange(8), 10)
    features = np.array([kind.features(teacher.draw_for(int(a))[0]) for a in labels])
    return nearest_neighbour_accuracy(kind, features, labels)


def test_signal_quality_falls_as_noise_rises():
    """Quality (1-NN accuracy, 80 poses, 3 teachers each): near perfect at level 1, well
    below at level 4. Measured at the time of writing: 100% and 72%."""
    at_one = np.mean([quality(1.0, s) for s in range(3)])
    at_four = np.mean([quality(4.0, s) for s in range(3)])
    assert at_one >= 0.97
    assert at_four < at_one - 0.1


def pose_run(task, seed: int, grounding, level: float = 1.0):
    setup = deal_runs(task, TeacherConfig(), 1, 60, seed)
    teacher = PosingTeacher(
        task.n_actions, np.random.default_rng(seed), PosingNoise().at_level(level)
    )
    return grounded_run(
        task,
        plan_intended_actions(task),
        setup.starts[0],
        setup.streams[:1],
        grounding,
        teacher.draw_for,
        60,
    )


def test_the_robot_learns_what_each_pose_means_from_feedback(large_task):
    """Simulated poses through the feedback-informed grounding: after 60 trials the
    gestures it found are the teacher's (final ARI near 1), and each means its action.

    Measured at the time of writing: ARI 1.0 in each of 4 runs, 8 gestures found of 8.
    """
    kind = HandPoseKind()
    for seed in range(4):
        grounding = FeedbackGrounding(kind, large_task.n_actions)
        run = pose_run(large_task, seed, grounding)
        assert run.final_ari >= 0.9, seed
        assert run.gestures_found <= run.gestures_used + 1
        # Every gesture the robot found means the action its poses were shown for.
        meant = run.record.intended[run.record.guidance >= 0]
        labels = grounding.labels
        assert meant.size == labels.size == run.signals_read
        for gesture in np.unique(labels):
            shown_for = np.bincount(meant[labels == gesture], minlength=8).argmax()
            assert grounding.meaning(int(gesture))[0] == shown_for


def test_feedback_grounding_beats_clustering_on_sloppy_poses(large_task):
    """At noise level 2 clustering splits gestures it cannot reunite; feedback re-grounds.
    Mean final ARI over 4 runs; measured at the time of writing: 0.75 against 0.03."""
    kind = HandPoseKind()
    feedback = [
        pose_run(large_task, s, FeedbackGrounding(kind, large_task.n_actions), 2.0).final_ari
        for s in range(4)
    ]
    clustering = [pose_run(large_task, s, OnlineClustering(kind), 2.0).final_ari for s in range(4)]
    assert np.mean(feedback) > np.mean(clustering) + 0.3


# --- heads ------------------------------------------------------------------------------

SCRIPT = [("still", 1.0), ("nod", 1.0), ("shake", 0.8), ("still", 2.0), ("nod", 0.5)]


def test_a_head_trace_follows_its_script():
    trace = head_trace(SCRIPT, np.random.default_rng(1))
    assert [v for v, _, _ in trace.events] == [1, -1, 1]
    assert np.all(np.diff(trace.times) > 0) and trace.times[0] == 0.0
    for value, start, end in trace.events:
        # A slack for the rounding of times summed step by step (far below a frame's 1/30 s).
        assert 2 / 2.6 - 1e-6 <= end - start <= 3 / 1.6 + 1e-6
        inside = (trace.times >= start) & (trace.times <= end)
        own, other = (trace.y, trace.x) if value == 1 else (trace.x, trace.y)
        # Each gesture swings its own axis by about NOSE_DEPTH * sin(angle), the other less.
        assert np.ptp(own[inside]) > NOSE_DEPTH * np.sin(np.radians(12 * 0.7))
        assert np.ptp(other[inside]) < 0.5 * np.ptp(own[inside])
    # Frames come at about the frame rate, some dropped.
    rate = trace.times.size / trace.times[-1]
    assert 12 < rate < 22


def test_head_traces_are_seeded_and_json_ready():
    one, two = (
        head_trace(SCRIPT, np.random.default_rng(2)),
        head_trace(SCRIPT, np.random.default_rng(2)),
    )
    assert one.to_json() == two.to_json()
    assert one.to_json() != head_trace(SCRIPT, np.random.default_rng(3)).to_json()
    with pytest.raises(ConfigError):
        head_trace([("wave", 1.0)], np.random.default_rng(0))
    with pytest.raises(ConfigError):
        head_trace(SCRIPT, np.random.default_rng(0), HeadNoise(fps=0.0))
