"""The camera's page modules under node's test runner, on traces the posing teacher makes.

The traces are generated here, at test time, into a temporary folder that
``tests/js/*.test.mjs`` read through ``SVFB_CAMERA_FIXTURES``: head traces with a
calibration (still, two nods, two shakes) and then nods and shakes at random, and hand
frames that the Python segmenter has already cut, for the page's segmenter to cut alike.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from svfb.signals.hand_poses import HoldSegmenter
from svfb.signals.posing_teacher import GESTURES, HeadNoise, PosingTeacher, head_trace

NODE = shutil.which("node")
JS_TESTS = Path(__file__).parents[1] / "js"
CALIBRATION = [("still", 1.5), ("nod", 0.8), ("nod", 1.0), ("shake", 0.8), ("shake", 1.0)]

pytestmark = pytest.mark.skipif(NODE is None, reason="node is not installed")


def head_fixture(seed: int, noise: HeadNoise) -> dict:
    """A calibration, then eight gestures at random with gaps of 0.6-2 s and a long still."""
    rng = np.random.default_rng(seed)
    script = list(CALIBRATION)
    for k in range(8):
        script.append((str(rng.choice(["nod", "shake"])), float(rng.uniform(0.6, 2.0))))
        if k == 3:
            script.append(("still", 4.0))
    trace = head_trace(script, rng, noise)
    data = trace.to_json()
    nods, shakes = trace.events[0:2], trace.events[2:4]
    data["calibration"] = {
        "still": [trace.phases[0][1], trace.phases[0][2]],
        "nods": [nods[0][1] - 0.2, nods[1][2] + 0.3],
        "shakes": [shakes[0][1] - 0.2, shakes[1][2] + 0.3],
    }
    data["from"] = shakes[1][2] + 0.5
    return data


def hand_fixture(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    teacher = PosingTeacher(1, rng)
    picks = rng.permutation(len(GESTURES))[:8]
    poses = [teacher.pose(GESTURES[int(k)]) for k in picks]
    hold = [int(h) for h in rng.integers(2, 16, len(poses))]
    shown = teacher.frames_for(poses, hold)
    segmenter = HoldSegmenter(motion_threshold=0.15, hold_frames=8)
    frames = [
        [{"side": h.side, "landmarks": h.landmarks.tolist()} for h in f] for f in shown.frames
    ]
    expected = [[i, pose.to_json()] for i, pose in segmenter.segment(shown.frames)]
    assert [i for i, _ in expected] == [first + 7 for first, n in shown.held if n >= 8]
    return {
        "settings": {"motionThreshold": 0.15, "holdFrames": 8},
        "frames": frames,
        "expected": expected,
    }


def test_the_page_modules_pass_node_tests_on_generated_traces(tmp_path):
    noises = [HeadNoise(), HeadNoise(tracking=0.006, fps=14.0, dropped=0.1)]
    heads = [head_fixture(seed, noises[seed % 2]) for seed in range(24)]
    (tmp_path / "head_traces.json").write_text(json.dumps(heads))
    hands = [hand_fixture(seed) for seed in range(6)]
    assert sum(len(h["expected"]) for h in hands) > 10
    (tmp_path / "hand_frames.json").write_text(json.dumps(hands))
    env = {**os.environ, "SVFB_CAMERA_FIXTURES": str(tmp_path)}
    done = subprocess.run(
        [str(NODE), "--test", *sorted(str(p) for p in JS_TESTS.glob("*.test.mjs"))],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout[-6000:] + done.stderr[-2000:]
    assert "# skipped 0" in done.stdout, done.stdout[-2000:]
    scores = json.loads((tmp_path / "head_scores.json").read_text())
    latencies = [x for s in scores for x in s["latencies"]]
    events = sum(s["truth"] for s in scores)
    print(
        f"head traces: {events} nods and shakes, {len(latencies)} recognised, "
        f"latency median {np.median(latencies):.2f} s, max {max(latencies):.2f} s"
    )
    assert len(latencies) == events
