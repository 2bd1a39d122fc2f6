"""A scripted teacher for the console tests: one gesture per intended action, always consistent.

It reads only what the page shows (the view) and answers with the message a person
would send. Its gesture mapping is its own: the software never sees it.
"""

from __future__ import annotations

import numpy as np

from svfb.teacher import plan_intended_actions


class ScriptedTeacher:
    def __init__(self, task, gesture_of_action: dict[int, int], uses_guidance: bool = True) -> None:
        self.intended = plan_intended_actions(task)
        self.gesture_of_action = gesture_of_action
        self.uses_guidance = uses_guidance
        self.n_objects = len(task.config.objects)
        self.objects_placed = 0
        self.trial_clean: list[bool] = []

    def next_message(self, view: dict) -> dict:
        phase = view["phase"]
        if phase == "object":
            obj = self.objects_placed % self.n_objects
            self.objects_placed += 1
            self.trial_clean.append(True)
            return {"type": "place", "object": obj}
        if phase == "guidance":
            wanted = self.gesture_of_action[int(self.intended[view["perceived"]["index"]])]
            if self.uses_guidance and view["recalled"] != wanted:
                return {"type": "guide", "gesture": wanted}
            return {"type": "act"}
        last = view["last"]
        right = last["action"] == self.intended[last["state"]]
        if not right:
            self.trial_clean[-1] = False
        return {"type": "feedback", "value": 1 if right else -1}

    def done(self, view: dict) -> bool:
        """All six objects sorted in a row, every action the intended one."""
        return (
            view["phase"] == "object"
            and len(self.trial_clean) >= self.n_objects
            and all(self.trial_clean[-self.n_objects :])
            and view["last_outcome"] == "sorted"
        )


def random_gesture_mapping(n_actions: int, n_gestures: int, seed: int) -> dict[int, int]:
    chosen = np.random.default_rng(seed).permutation(n_gestures)[:n_actions]
    return {a: int(g) for a, g in enumerate(chosen)}


class PlannedTeacher:
    """A scripted teacher for any task: its own planner gives the right action in each state.

    It cycles through the task's named starts, guides with its own gesture for the
    intended action unless the robot already recalls it, and nods a right action,
    shakes a wrong one.
    """

    def __init__(self, task, gesture_of_action: dict[int, int], n_starts: int) -> None:
        self.intended = plan_intended_actions(task)
        self.gesture_of_action = gesture_of_action
        self.n_starts = n_starts
        self.started = 0

    def next_message(self, view: dict) -> dict:
        phase = view["phase"]
        if phase == "object":
            start = self.started % self.n_starts
            self.started += 1
            return {"type": "place", "object": start}
        if phase == "guidance":
            wanted = self.gesture_of_action[int(self.intended[view["perceived"]["index"]])]
            if view["recalled"] != wanted:
                return {"type": "guide", "gesture": wanted}
            return {"type": "act"}
        last = view["last"]
        right = last["action"] == self.intended[last["state"]]
        return {"type": "feedback", "value": 1 if right else -1}
