"""Protocol texts the lab tests share: the shipped example and a small two-condition study."""

from __future__ import annotations

from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "paper-study.toml"

# Two conditions, each object shown once: a whole study in seconds.
SMALL_STUDY = """
[study]
name = "small-study"
seed = 3
gestures = 10

[design]
kind = "within"

[presentation]
orders = [[0, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 0]]
per_object = { small = 1 }

[[conditions]]
id = "svfb"
learner = "svfb"
state_space = "small"

[[conditions]]
id = "fb"
learner = "fb"
state_space = "small"

[consent]
text = "You agree to take part."

[instructions]
text = "Teach the robot to sort."

[questionnaires]
after_each_condition = ["nasa-tlx", "ease"]
at_end = ["sus"]

[[likert]]
id = "ease"
points = 5
items = [
    { id = "easy", text = "Teaching was easy." },
    { id = "tiring", text = "Teaching was tiring.", reverse = true },
]
"""

# One FrozenLake condition beside one sorting condition: the lab teaches any task spec.
MIXED_TASK_STUDY = """
[study]
name = "mixed-tasks"
seed = 5
gestures = 10

[design]
kind = "within"

[presentation]
orders = [[0, 1, 2, 3, 4, 5]]
per_object = { small = 1, start = 2 }

[[conditions]]
id = "lake"
learner = "svfb"
task = "gymnasium:FrozenLake-v1"
task_kwargs = { is_slippery = false }

[[conditions]]
id = "sorting"
learner = "svfb"
state_space = "small"

[consent]
text = "You agree to take part."

[instructions]
text = "Teach the robot."
"""
