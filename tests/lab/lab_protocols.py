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

# What a study with people has: a practice round, instructions per condition, a palette
# and a drawn condition, a form before the start, anchored scales, free text, a debrief.
PEOPLE_STUDY = """
[study]
name = "people-study"
seed = 3
gestures = 10
abandon_after = 90
participant_param = "PROLIFIC_PID"

[design]
kind = "within"

[presentation]
orders = [[0, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 0]]
per_object = { small = 1 }

[practice]
learner = "fb"
state_space = "small"
presentations = 1
instructions = "A practice round to try the buttons: nothing in it counts."

[[conditions]]
id = "palette"
learner = "svfb"
state_space = "small"
instructions = "Show the robot a symbol of the palette before it acts."

[[conditions]]
id = "drawn"
learner = "svfb"
state_space = "small"
signal = "strokes"
grounding = "clustering"
instructions = "Draw a stroke on the pad for the robot before it acts."

[consent]
text = "You agree to take part."

[instructions]
text = "Teach the robot to sort."

[debrief]
text = "Thank you. The study compared two ways of showing the robot what to do."

[questionnaires]
at_start = ["about-you"]
after_each_condition = ["nasa-tlx", "ease"]
at_end = ["sus", "comments"]

[[likert]]
id = "ease"
title = "Teaching the robot"
points = 5
items = [
    { id = "easy", text = "Teaching was easy." },
    { id = "tiring", text = "Teaching was tiring.", reverse = true },
]

[[form]]
id = "about-you"
title = "About you"
items = [
    { id = "age", text = "Your age in years", kind = "number", min = 18, max = 99 },
    { id = "hand", text = "Which hand do you write with?", kind = "choice", options = ["left", "right", "both"], required = false },
    { id = "check", text = "To show that you read this, choose 'often'.", kind = "choice", options = ["never", "sometimes", "often"], expect = "often" },
]

[[form]]
id = "comments"
title = "Anything else?"
items = [{ id = "remarks", text = "Anything you would like to tell us", required = false }]
"""
