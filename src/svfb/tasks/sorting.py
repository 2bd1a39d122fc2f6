"""The paper's object-sorting domain as a finite task (docs/sorting-task.md).

The world state is (left hand, right hand, object location, which object, whether it
has been photographed); the robot perceives (left hand, right hand, object location,
descriptor), the paper's ``S = (L_lh, L_rh, L_o, D)``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal

import numpy as np

from svfb.tasks.finite import FiniteTask, TaskError


class Action(IntEnum):
    """The robot's nine elementary actions, in the paper's order. "Left" is towards z3."""

    TakePicture = 0
    LeftHandMoveLeft = 1
    LeftHandMoveRight = 2
    LeftHandPick = 3
    LeftHandPlace = 4
    RightHandMoveLeft = 5
    RightHandMoveRight = 6
    RightHandPick = 7
    RightHandPlace = 8


LEFT_HAND_ZONES = ("z2", "z3")
RIGHT_HAND_ZONES = ("z1", "z2")
OBJECT_LOCATIONS = ("z1", "z2", "z3", "lh", "rh", "unknown")
Z1, Z2, Z3, IN_LEFT, IN_RIGHT, UNKNOWN = range(6)
UNKNOWN_VALUE = "Unknown"


@dataclass(frozen=True)
class SortingObject:
    """A physical object the teacher can put on z2."""

    type: str  # "Plain" or "Pattern"
    colour: str
    size: str

    @property
    def label(self) -> str:
        return f"{self.size} {self.colour} {self.type}"


PAPER_OBJECTS: tuple[SortingObject, ...] = (
    SortingObject("Plain", "Red", "Large"),
    SortingObject("Plain", "Green", "Small"),
    SortingObject("Plain", "Blue", "Large"),
    SortingObject("Pattern", "Red", "Small"),
    SortingObject("Pattern", "Green", "Large"),
    SortingObject("Pattern", "Blue", "Small"),
)

Condition = Literal["small", "large"]


@dataclass(frozen=True)
class SortingConfig:
    """Which variant of the sorting task to build."""

    condition: Condition = "large"
    """small: the robot perceives only the type (72 states); large: type, colour and size (864)."""
    take_picture: bool = False
    """Include TakePicture: trials start with the object unseen (the paper's robot protocol)."""
    swapped_rule: bool = False
    """Plain objects belong in z3 and Pattern ones in z1 (the changed task of the relearning study)."""
    colours: tuple[str, ...] = ("Red", "Green", "Blue")
    """Colour values of the large condition's descriptor; more values give a larger state space."""
    sizes: tuple[str, ...] = ("Large", "Small")
    """Size values of the large condition's descriptor."""
    objects: tuple[SortingObject, ...] = PAPER_OBJECTS
    """The objects the teacher presents."""
    time_limit: int = 100
    """Steps after which a trial is cut short."""

    def __post_init__(self) -> None:
        if self.condition not in ("small", "large"):
            raise TaskError(f"unknown sorting condition {self.condition!r}: use 'small' or 'large'")
        for obj in self.objects:
            if obj.type not in ("Plain", "Pattern"):
                raise TaskError(f"object type must be Plain or Pattern, got {obj.type!r}")
            if obj.colour not in self.colours or obj.size not in self.sizes:
                raise TaskError(f"object {obj.label!r} uses a colour or size the descriptor lacks")
        if not self.objects:
            raise TaskError("the sorting task needs at least one object")

    @property
    def descriptor_names(self) -> tuple[str, ...]:
        if self.condition == "small":
            return ("Plain", "Pattern", UNKNOWN_VALUE)
        values = itertools.product(
            ("Plain", "Pattern", UNKNOWN_VALUE),
            (*self.colours, UNKNOWN_VALUE),
            (*self.sizes, UNKNOWN_VALUE),
        )
        return tuple("/".join(v) for v in values)

    def descriptor_of(self, obj: SortingObject | None) -> int:
        """Index of the descriptor the robot perceives; ``None`` means not photographed."""
        names = self.descriptor_names
        if obj is None:
            return len(names) - 1  # all features unknown is the last combination
        if self.condition == "small":
            return names.index(obj.type)
        return names.index(f"{obj.type}/{obj.colour}/{obj.size}")

    def descriptor_type(self, descriptor: int) -> str:
        """ "Plain", "Pattern" or "Unknown": the type a descriptor shows."""
        return self.descriptor_names[descriptor].split("/")[0]

    def zone_for(self, obj_type: str) -> int:
        plain_zone, pattern_zone = (Z3, Z1) if self.swapped_rule else (Z1, Z3)
        return plain_zone if obj_type == "Plain" else pattern_zone


@dataclass(frozen=True)
class WorldState:
    """A decoded world state of the sorting task."""

    left_hand: str
    right_hand: str
    location: str
    object_index: int
    photographed: bool


@dataclass(frozen=True)
class PerceivedState:
    """A perceived state of the sorting task, by its parts.

    ``type``, ``colour`` and ``size`` are ``"Unknown"`` where the robot has not seen the
    feature yet, and ``None`` where its condition never perceives that feature.
    """

    index: int
    left_hand: str
    right_hand: str
    location: str
    type: str
    colour: str | None
    size: str | None


@dataclass(frozen=True, eq=False, repr=False)
class SortingTask(FiniteTask):
    """The sorting task; a :class:`FiniteTask` that can also decode its world states."""

    config: SortingConfig = field(default_factory=SortingConfig)

    def start_world(self, object_index: int) -> int:
        """The world state a trial starts in when the teacher puts this object on z2."""
        if not 0 <= object_index < len(self.config.objects):
            raise TaskError(
                f"object {object_index} does not exist (0..{len(self.config.objects) - 1})"
            )
        location = UNKNOWN if self.config.take_picture else Z2
        return _world_index(1, 0, location, object_index, not self.config.take_picture, self.config)

    def describe_state(self, state: int) -> PerceivedState:
        """What the robot perceives in ``state``, part by part (the inverse of its index)."""
        names = self.config.descriptor_names
        if not 0 <= state < len(self.state_names):
            raise TaskError(f"state {state} does not exist (0..{len(self.state_names) - 1})")
        descriptor, rest = state % len(names), state // len(names)
        location, rest = rest % 6, rest // 6
        right, left = rest % 2, rest // 2
        parts = names[descriptor].split("/")
        return PerceivedState(
            state,
            LEFT_HAND_ZONES[left],
            RIGHT_HAND_ZONES[right],
            OBJECT_LOCATIONS[location],
            parts[0],
            parts[1] if len(parts) > 1 else None,
            parts[2] if len(parts) > 2 else None,
        )

    def decode_world(self, world: int) -> WorldState:
        n_objects = len(self.config.objects)
        photographed = bool(world % 2)
        rest = world // 2
        obj, rest = rest % n_objects, rest // n_objects
        location, rest = rest % 6, rest // 6
        right, left = rest % 2, rest // 2
        return WorldState(
            LEFT_HAND_ZONES[left],
            RIGHT_HAND_ZONES[right],
            OBJECT_LOCATIONS[location],
            obj,
            photographed,
        )


def _world_index(
    left: int, right: int, location: int, obj: int, photographed: bool, config: SortingConfig
) -> int:
    return (((left * 2 + right) * 6 + location) * len(config.objects) + obj) * 2 + int(photographed)


def _state_index(left: int, right: int, location: int, descriptor: int, n_descriptors: int) -> int:
    return ((left * 2 + right) * 6 + location) * n_descriptors + descriptor


def _left_zone(left: int) -> int:
    return (Z2, Z3)[left]


def _right_zone(right: int) -> int:
    return (Z1, Z2)[right]


def make_sorting_task(config: SortingConfig | None = None, **overrides: object) -> SortingTask:
    """Build the sorting task.

    Args:
        config: the variant to build; keyword overrides replace its fields,
            e.g. ``make_sorting_task(condition="small", take_picture=True)``.
    """
    if config is None:
        config = SortingConfig(**overrides)  # type: ignore[arg-type]
    elif overrides:
        config = SortingConfig(**{**config.__dict__, **overrides})  # type: ignore[arg-type]

    actions = list(Action) if config.take_picture else list(Action)[1:]
    descriptors = config.descriptor_names
    n_d = len(descriptors)
    n_objects = len(config.objects)
    n_worlds = 2 * 2 * 6 * n_objects * 2

    next_world = np.zeros((n_worlds, len(actions), 1), np.int32)
    reward = np.zeros((n_worlds, len(actions), 1))
    terminal = np.zeros((n_worlds, len(actions), 1), bool)
    success = np.zeros((n_worlds, len(actions), 1), bool)
    observation = np.zeros(n_worlds, np.int32)
    start = np.zeros(n_worlds)

    for left, right, location, obj, photographed in itertools.product(
        range(2), range(2), range(6), range(n_objects), (False, True)
    ):
        w = _world_index(left, right, location, obj, photographed, config)
        the_object = config.objects[obj]
        observation[w] = _state_index(
            left, right, location, config.descriptor_of(the_object if photographed else None), n_d
        )
        for i, action in enumerate(actions):
            outcome = _apply(action, left, right, location, photographed)
            n_left, n_right, n_location, n_photographed, placed = outcome
            next_world[w, i, 0] = _world_index(
                n_left, n_right, n_location, obj, n_photographed, config
            )
            if placed:
                correct = n_location == config.zone_for(the_object.type)
                terminal[w, i, 0] = True
                success[w, i, 0] = correct
                reward[w, i, 0] = 1.0 if correct else -1.0

    for obj in range(n_objects):
        location = UNKNOWN if config.take_picture else Z2
        start[_world_index(1, 0, location, obj, not config.take_picture, config)] = 1.0 / n_objects

    undesired = np.zeros(2 * 2 * 6 * n_d, bool)
    state_names = []
    for left, right, location, d in itertools.product(range(2), range(2), range(6), range(n_d)):
        shown_type = config.descriptor_type(d)
        held_by = {IN_LEFT: Z3, IN_RIGHT: Z1}.get(location)
        if held_by is not None:
            wrong_hand = shown_type != UNKNOWN_VALUE and config.zone_for(shown_type) != held_by
            undesired[_state_index(left, right, location, d, n_d)] = (
                wrong_hand or shown_type == UNKNOWN_VALUE
            )
        state_names.append(
            f"lh={LEFT_HAND_ZONES[left]} rh={RIGHT_HAND_ZONES[right]}"
            f" object={OBJECT_LOCATIONS[location]} D={descriptors[d]}"
        )

    world_names = []
    for left, right, location, obj, photographed in itertools.product(
        range(2), range(2), range(6), range(n_objects), (False, True)
    ):
        world_names.append(
            f"lh={LEFT_HAND_ZONES[left]} rh={RIGHT_HAND_ZONES[right]} object={OBJECT_LOCATIONS[location]}"
            f" {config.objects[obj].label}{'' if photographed else ' (unseen)'}"
        )

    suffix = "-picture" if config.take_picture else ""
    return SortingTask(
        name=f"sorting-{config.condition}{suffix}{'-swapped' if config.swapped_rule else ''}",
        state_names=tuple(state_names),
        action_names=tuple(a.name for a in actions),
        next_world=next_world,
        probability=np.ones_like(reward),
        reward=reward,
        terminal=terminal,
        success=success,
        observation=observation,
        start_probability=start,
        undesired=undesired,
        time_limit=config.time_limit,
        world_names=tuple(world_names),
        config=config,
    )


def _apply(action: Action, left: int, right: int, location: int, photographed: bool):
    """One action's effect: (left, right, location, photographed, placed on z1/z3)."""
    left_zone, right_zone = _left_zone(left), _right_zone(right)
    # An object whose location is still unknown lies on z2.
    lies_on = Z2 if location == UNKNOWN else location
    if action is Action.TakePicture:
        if lies_on == Z2:
            return left, right, Z2, True, False
        if location in (IN_LEFT, IN_RIGHT):
            # The camera sees only z2, which is empty: the picture shows nothing and the
            # descriptor becomes Unknown (the paper's own undesired state, Section V).
            return left, right, location, False, False
    elif action is Action.LeftHandMoveLeft:
        if left == 0:
            return 1, right, location, photographed, False
    elif action is Action.LeftHandMoveRight:
        if left == 1:
            return 0, right, location, photographed, False
    elif action is Action.RightHandMoveLeft:
        if right == 0:
            return left, 1, location, photographed, False
    elif action is Action.RightHandMoveRight:
        if right == 1:
            return left, 0, location, photographed, False
    elif action is Action.LeftHandPick:
        if location not in (IN_LEFT, IN_RIGHT) and lies_on == left_zone:
            return left, right, IN_LEFT, photographed, False
    elif action is Action.RightHandPick:
        if location not in (IN_LEFT, IN_RIGHT) and lies_on == right_zone:
            return left, right, IN_RIGHT, photographed, False
    elif action is Action.LeftHandPlace:
        if location == IN_LEFT:
            return left, right, left_zone, photographed, left_zone != Z2
    elif action is Action.RightHandPlace:
        if location == IN_RIGHT:
            return left, right, right_zone, photographed, right_zone != Z2
    return left, right, location, photographed, False


def reachable_perceived_states(task: FiniteTask, *, after_placement: bool = False) -> np.ndarray:
    """``bool [S]``: the perceived states some sequence of actions reaches from a trial start.

    Args:
        task: the task (any :class:`FiniteTask`; the sorting task is the one it is for).
        after_placement: also count the states a trial ends in (the object put in z1 or
            z3), which are perceived but never acted in.
    """
    possible = task.probability > 0
    reached = task.start_probability > 0
    frontier = reached.copy()
    while frontier.any():
        # Worlds a trial goes on from: an ending transition stops the trial there.
        going_on = possible[frontier] & ~task.terminal[frontier]
        following = np.zeros_like(reached)
        following[task.next_world[frontier][going_on]] = True
        frontier = following & ~reached
        reached |= following
    states = np.zeros(task.n_states, bool)
    states[task.observation[reached]] = True
    if after_placement:
        ending = possible & task.terminal & reached[:, None, None]
        states[task.observation[task.next_world[ending]]] = True
    return states
