"""What no part of a participant's view may hold: one list for the console's tests and the
lab's, so that both check the same thing."""

from __future__ import annotations

RESEARCHERS_ONLY = {
    "learner",
    "condition",
    "picture",
    "pace",
    "teaching",
    "values",
    "meanings",
    "meaning",
    "history",
    "summary",
    "digest",
    "task_reward",
    "learned",
    "alone",
    "state",  # a state number (the sorting task's frame has none)
    "guidance",
    "negative_feedback",
}
"""Keys of the researcher's view that no part of a participant's view may hold."""


def keys_of(value) -> set[str]:
    """Every key at any depth of a JSON value."""
    if isinstance(value, dict):
        return set(value) | {k for v in value.values() for k in keys_of(v)}
    if isinstance(value, list):
        return {k for v in value for k in keys_of(v)}
    return set()
