"""The simulated posing teacher: hand poses for guidance, head nods and shakes for feedback.

Hands: a simple skeleton of a right hand (MediaPipe's 21 landmarks: the wrist, and four
joints per finger) is bent into the paper's five hand states -- pointing right, left or
to the middle of the table, raised open, raised closed -- and turned to face the way the
state says. A left hand is the mirror image. Each run deals every action a distinct
gesture from a library of one- and two-hand poses (:data:`GESTURES`); every pose shown
is its gesture with noise (:class:`PosingNoise`): the hand's turn and tilt, each joint's
bend, the finger spread, landmark jitter, a rare sloppy pose, and where in the frame
and how large the hand is (which normalisation removes).

Frames (:meth:`PosingTeacher.frames_for`): a pose is shown as the tracker would see it
frame by frame -- the hand moving in, held with small tracking jitter for some frames,
moving away -- for the hold segmenter.

Heads (:func:`head_trace`): the nose tip's offset from the face's centre, in face widths,
over time, as a face tracker reports it: still stretches, nods (pitch swings) and shakes
(yaw swings) of varying speed, size and count, with timing noise (uneven and dropped
frames), tracking noise, drift and some motion on the other axis.

Everything comes from the ``numpy.random.Generator`` passed in: one seed, one teacher.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from itertools import combinations_with_replacement

import numpy as np

from svfb.errors import ConfigError
from svfb.signals.hand_poses import N_LANDMARKS, Hand, HandPose

# --- the hand skeleton ----------------------------------------------------------------
# A right hand raised with its palm to the camera, fingers up: image x right, y down,
# z towards the camera negative. Units: about a palm's width.

_BASES = {  # finger -> (base joint x, y), its segment lengths base to tip
    "thumb": ((0.30, -0.25), (0.40, 0.32, 0.27)),
    "index": ((0.34, -1.00), (0.45, 0.27, 0.22)),
    "middle": ((0.10, -1.05), (0.50, 0.30, 0.24)),
    "ring": ((-0.13, -1.00), (0.46, 0.28, 0.22)),
    "little": ((-0.33, -0.90), (0.36, 0.22, 0.20)),
}
_FINGERS = ("thumb", "index", "middle", "ring", "little")
_SPLAY = {"thumb": 45.0, "index": 8.0, "middle": 0.0, "ring": -8.0, "little": -16.0}
"""Degrees each finger leans from straight up (positive: towards the thumb), fully spread."""

_EXTENDED = (5.0, 5.0, 5.0)
_CURLED = (80.0, 100.0, 60.0)
_THUMB_TUCKED = (40.0, 50.0, 30.0)

STATES = ("point-right", "point-left", "point-middle", "open", "closed")
"""The paper's five hand states, as a right hand makes them (a left hand mirrors them)."""

_STATE_BENDS = {  # state -> per finger (joint bends, spread share)
    "open": {f: (_EXTENDED, 1.0) for f in _FINGERS},
    "closed": {"thumb": (_THUMB_TUCKED, 0.3), **{f: (_CURLED, 0.2) for f in _FINGERS[1:]}},
    "point": {
        "thumb": (_THUMB_TUCKED, 0.3),
        "index": (_EXTENDED, 0.3),
        **{f: (_CURLED, 0.2) for f in _FINGERS[2:]},
    },
}
_STATE_TURN = {  # state -> (bends, in-plane turn in degrees, tilt towards the camera)
    "point-right": ("point", 90.0, 0.0),
    "point-left": ("point", -90.0, 0.0),
    "point-middle": ("point", 180.0, 40.0),
    "open": ("open", 0.0, 0.0),
    "closed": ("closed", 0.0, 0.0),
}


GESTURES: tuple[tuple[str, ...], ...] = (
    *((state,) for state in STATES),
    *combinations_with_replacement(STATES, 2),
)
"""Every distinct gesture: one hand in a state, or two hands in two states (in either order:
a two-hand pose is its own mirror image). 5 + 15 = 20."""


def gesture_name(gesture: tuple[str, ...]) -> str:
    return "+".join(gesture)


def _finger_landmarks(finger: str, bends: tuple[float, ...], spread: float) -> np.ndarray:
    """The four landmarks of one finger (base to tip) of the upright right hand."""
    (bx, by), lengths = _BASES[finger]
    lean = np.radians(_SPLAY[finger] * spread)
    up = np.array([np.sin(lean), -np.cos(lean), 0.0])
    if finger == "thumb":
        # The thumb folds across the palm (towards -x) and towards the camera.
        fold = np.array([-1.0, 0.0, -0.4]) / np.sqrt(1.16)
    else:
        fold = np.array([0.0, 0.0, -1.0])
    points = [np.array([bx, by, 0.0])]
    angle = 0.0
    for length, bend in zip(lengths, bends, strict=True):
        angle += np.radians(bend)
        points.append(points[-1] + length * (np.cos(angle) * up + np.sin(angle) * fold))
    return np.array(points)


def hand_skeleton(
    state_bends: Mapping[str, tuple[tuple[float, ...], float]],
    turn: float,
    tilt: float,
) -> np.ndarray:
    """21 landmarks of a right hand bent as ``state_bends``, turned ``turn`` degrees in the
    image plane (clockwise, so 90 points the fingers right) and tilted ``tilt`` degrees
    about the image's x axis (fingers towards the camera)."""
    points = [np.zeros(3)]
    for finger in _FINGERS:
        bends, spread = state_bends[finger]
        points.extend(_finger_landmarks(finger, bends, spread))
    hand = np.array(points)
    t = np.radians(tilt)
    tilt_matrix = np.array([[1, 0, 0], [0, np.cos(t), np.sin(t)], [0, -np.sin(t), np.cos(t)]])
    r = np.radians(turn)
    turn_matrix = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    return hand @ tilt_matrix.T @ turn_matrix.T


def prototype(state: str) -> np.ndarray:
    """The clean landmarks of ``state`` on a right hand, wrist at the origin (``[21, 3]``)."""
    bends, turn, tilt = _STATE_TURN[state]
    return hand_skeleton(_STATE_BENDS[bends], turn, tilt)


def mirror(landmarks: np.ndarray) -> np.ndarray:
    """The mirror image across the vertical line through the origin (a right hand made left)."""
    out = np.array(landmarks, dtype=np.float64)
    out[..., 0] = -out[..., 0]
    return out


# --- noise --------------------------------------------------------------------------


@dataclass(frozen=True)
class PosingNoise:
    """How a simulated teacher's poses differ from their gesture. The defaults are level 1."""

    turn: float = 8.0
    """Standard deviation of the hand's turn in the image plane, in degrees."""
    tilt: float = 8.0
    """Standard deviation of the hand's tilt out of the image plane, in degrees."""
    bend: float = 10.0
    """Standard deviation of each joint's bend, in degrees."""
    spread: float = 0.15
    """Standard deviation of the finger spread, as a share of a full spread."""
    jitter: float = 0.03
    """Standard deviation of the noise on every landmark, in palm widths."""
    sloppy: float = 0.03
    """Probability that a pose is sloppy: its turn, tilt, bends and jitter three times larger."""
    tracking: float = 0.01
    """Frame-to-frame tracking jitter while a pose is held, in palm widths (for frames)."""

    def validate(self) -> None:
        for name in ("turn", "tilt", "bend", "spread", "jitter", "tracking"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"posing noise: {name} must be non-negative")
        if not 0.0 <= self.sloppy <= 1.0:
            raise ConfigError("posing noise: sloppy must be a probability in [0, 1]")

    def at_level(self, level: float) -> PosingNoise:
        """This noise with every knob but tracking scaled by ``level`` (0: clean poses)."""
        if not level >= 0.0:
            raise ConfigError(f"a noise level must be non-negative, got {level}")
        return replace(
            self,
            turn=self.turn * level,
            tilt=self.tilt * level,
            bend=self.bend * level,
            spread=self.spread * level,
            jitter=self.jitter * level,
            sloppy=min(1.0, self.sloppy * level),
        )


# --- the teacher ------------------------------------------------------------------------


@dataclass(frozen=True)
class PoseFrames:
    """A stretch of tracked frames and which of them should complete a held pose."""

    frames: list[list[Hand]]
    held: list[tuple[int, int]] = field(default_factory=list)
    """(first frame, frames held) of each still stretch."""


class PosingTeacher:
    """One run's posing teacher.

    Args:
        n_actions: the task's number of actions.
        rng: the run's generator; the gesture assignment and every pose come from it.
        noise: how sloppy the poses are.
        synonyms: distinct gestures per action; each pose picks one of them at random.
        gestures: the gesture library to deal from (default: all of :data:`GESTURES`).
    """

    def __init__(
        self,
        n_actions: int,
        rng: np.random.Generator,
        noise: PosingNoise = PosingNoise(),
        synonyms: int = 1,
        gestures: tuple[tuple[str, ...], ...] = GESTURES,
    ) -> None:
        noise.validate()
        if synonyms < 1:
            raise ConfigError(f"synonyms must be at least 1, got {synonyms}")
        needed = n_actions * synonyms
        if needed > len(gestures):
            raise ConfigError(
                f"{n_actions} actions x {synonyms} synonyms need {needed} gestures; the library has {len(gestures)}"
            )
        self.rng = rng
        self.noise = noise
        chosen = rng.permutation(len(gestures))[:needed]
        self.gesture_of: list[list[tuple[str, ...]]] = [
            [gestures[chosen[a * synonyms + k]] for k in range(synonyms)] for a in range(n_actions)
        ]
        # A one-hand gesture is made with the hand this teacher prefers for it.
        self.hand_for = {g: ("left", "right")[int(rng.integers(2))] for g in gestures}

    def _state_landmarks(self, state: str, sloppiness: float) -> np.ndarray:
        noise, rng = self.noise, self.rng
        bends_name, turn, tilt = _STATE_TURN[state]
        bent = {
            finger: (
                tuple(b + rng.normal(0.0, noise.bend * sloppiness) for b in bends),
                float(np.clip(spread + rng.normal(0.0, noise.spread), 0.0, 1.5)),
            )
            for finger, (bends, spread) in _STATE_BENDS[bends_name].items()
        }
        hand = hand_skeleton(
            bent,
            turn + rng.normal(0.0, noise.turn * sloppiness),
            tilt + rng.normal(0.0, noise.tilt * sloppiness),
        )
        return hand + rng.normal(0.0, noise.jitter * sloppiness, hand.shape)

    def pose(self, gesture: tuple[str, ...]) -> HandPose:
        """A noisy pose of ``gesture``, in image units (a 4:3 frame 1.33 wide, 1 high)."""
        rng = self.rng
        sloppiness = 3.0 if self.noise.sloppy > 0.0 and rng.random() < self.noise.sloppy else 1.0
        if len(gesture) == 1:
            sides = [self.hand_for[gesture]]
        else:
            sides = ["left", "right"]
        hands = []
        for side, state in zip(sides, gesture, strict=True):
            shape = self._state_landmarks(state, sloppiness)
            if side == "left":
                shape = mirror(shape)
            size = 0.06 * np.exp(rng.normal(0.0, 0.2))  # palm width, share of frame height
            centre_x = (0.45 if side == "left" else 0.9) + rng.normal(0.0, 0.05)
            centre = np.array([centre_x, 0.6 + rng.normal(0.0, 0.05), 0.0])
            hands.append(Hand(side, centre + size * shape))
        return HandPose(tuple(hands))

    def gesture_for(self, action: int) -> tuple[str, ...]:
        """Which of the action's synonyms the next pose shows."""
        synonyms = self.gesture_of[action]
        return synonyms[int(self.rng.integers(len(synonyms)))] if len(synonyms) > 1 else synonyms[0]

    def draw_for(self, action: int) -> tuple[HandPose, str]:
        """A pose meaning ``action`` and its gesture's name (the hand of :func:`grounded_run`)."""
        gesture = self.gesture_for(action)
        return self.pose(gesture), gesture_name(gesture)

    def frames_for(
        self, poses: list[HandPose], hold: list[int], move_frames: int = 4, gap_frames: int = 3
    ) -> PoseFrames:
        """Frames showing each pose in turn: moved in, held ``hold[i]`` frames, moved out.

        Moving, the hands travel half a palm width or more per frame; held, they jitter
        by ``noise.tracking``; between poses come ``gap_frames`` frames without hands.
        """
        if len(hold) != len(poses):
            raise ConfigError("frames_for needs one hold length per pose")
        frames: list[list[Hand]] = []
        held: list[tuple[int, int]] = []
        for pose, n_held in zip(poses, hold, strict=True):
            frames.extend([] for _ in range(gap_frames))
            frames.extend(self._moving(pose, move_frames, towards=True))
            held.append((len(frames), n_held))
            frames.extend(self._jittered(pose) for _ in range(n_held))
            frames.extend(self._moving(pose, move_frames, towards=False))
        return PoseFrames(frames, held)

    def _palm(self, hand: Hand) -> float:
        return float(np.linalg.norm(hand.landmarks[5] - hand.landmarks[0]))

    def _jittered(self, pose: HandPose) -> list[Hand]:
        sigma = self.noise.tracking
        return [
            Hand(
                h.side, h.landmarks + self.rng.normal(0.0, sigma * self._palm(h), (N_LANDMARKS, 3))
            )
            for h in pose.hands
        ]

    def _moving(self, pose: HandPose, n: int, towards: bool) -> list[list[Hand]]:
        """The pose carried in from below (or out downwards), a palm width per frame or more."""
        out = []
        for k in range(n):
            steps = (n - k) if towards else (k + 1)
            shifted = [
                Hand(h.side, h.landmarks + np.array([0.0, steps * 1.2 * self._palm(h), 0.0]))
                for h in pose.hands
            ]
            out.append(self._jittered(HandPose(tuple(shifted))))
        return out


# --- heads ------------------------------------------------------------------------------


NOSE_DEPTH = 0.55
"""How far the nose tip stands in front of the face's centre, in face widths: turning the
head by an angle moves the tip by about this times the angle's sine."""


@dataclass(frozen=True)
class HeadTrace:
    """Nose-tip offsets over time and what the head did.

    ``times``, ``x``, ``y``: float64 ``[n]`` (seconds; face widths, x right, y down).
    ``events``: (value, start, end) of each nod (+1) and shake (-1), in seconds.
    ``phases``: (name, start, end) of each stretch of the script.
    """

    times: np.ndarray
    x: np.ndarray
    y: np.ndarray
    events: list[tuple[int, float, float]]
    phases: list[tuple[str, float, float]]

    def to_json(self) -> dict:
        return {
            "samples": [
                {"t": float(t), "x": float(x), "y": float(y)}
                for t, x, y in zip(self.times, self.x, self.y, strict=True)
            ],
            "events": [{"value": v, "start": s, "end": e} for v, s, e in self.events],
            "phases": [{"name": n, "start": s, "end": e} for n, s, e in self.phases],
        }


@dataclass(frozen=True)
class HeadNoise:
    """How a simulated head moves. The defaults are level 1."""

    fps: float = 18.0
    """Mean frames per second the tracker delivers."""
    frame_jitter: float = 0.2
    """Standard deviation of each frame interval, as a share of the mean interval."""
    dropped: float = 0.05
    """Probability that a frame is dropped."""
    tracking: float = 0.004
    """Standard deviation of the noise on each offset, in face widths."""
    drift: float = 0.01
    """Standard deviation of the slow wander of the resting head, in face widths per second."""
    cross: float = 0.15
    """The other axis' swing as a share of a gesture's own."""
    nod_degrees: float = 12.0
    """Mean pitch swing of a nod, in degrees (each gesture varies by ±30%)."""
    shake_degrees: float = 15.0
    """Mean yaw swing of a shake, in degrees."""

    def validate(self) -> None:
        if not self.fps > 0:
            raise ConfigError("head noise: fps must be positive")
        if not 0.0 <= self.dropped < 1.0:
            raise ConfigError("head noise: dropped must be a probability below 1")
        for name in ("frame_jitter", "tracking", "drift", "cross", "nod_degrees", "shake_degrees"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"head noise: {name} must be non-negative")


def _gesture_angle(
    kind: str, t: np.ndarray, start: float, rng: np.random.Generator, noise: HeadNoise
) -> tuple[np.ndarray, np.ndarray, float]:
    """The swing of one nod or shake: (own-axis angle, other-axis angle, end time)."""
    cycles = int(rng.integers(2, 4))
    frequency = rng.uniform(1.6, 2.6)
    end = start + cycles / frequency
    degrees = (noise.nod_degrees if kind == "nod" else noise.shake_degrees) * rng.uniform(0.7, 1.3)
    phase = np.clip((t - start) * frequency, 0.0, cycles)
    # Down (or left) first, back through the rest, and up: each cycle one full swing.
    swing = np.radians(degrees) * np.sin(2 * np.pi * phase)
    return swing, noise.cross * swing * rng.uniform(-1.0, 1.0), end


def head_trace(
    script: list[tuple[str, float]], rng: np.random.Generator, noise: HeadNoise = HeadNoise()
) -> HeadTrace:
    """The nose-tip trace of a head following ``script``.

    ``script`` is ``("still", seconds)``, ``("nod", gap)`` or ``("shake", gap)`` entries:
    a gesture lasts 2 or 3 swings at 1.6-2.6 swings a second and is followed by ``gap``
    seconds of stillness.
    """
    noise.validate()
    plan, t0 = [], 0.0
    for kind, seconds in script:
        if kind not in ("still", "nod", "shake") or not seconds >= 0:
            raise ConfigError(
                f"a head script step is (still|nod|shake, seconds >= 0), got {kind!r}"
            )
        plan.append((kind, t0 + rng.uniform(0.0, 0.1) * (kind != "still")))
        t0 = plan[-1][1] + (seconds if kind == "still" else 1.9 + seconds)
    times = _frame_times(t0, rng, noise)
    pitch, yaw = np.zeros_like(times), np.zeros_like(times)
    events, phases = [], []
    for (kind, start), (_, seconds) in zip(plan, script, strict=True):
        if kind == "still":
            phases.append(("still", start, start + seconds))
            continue
        own, other, end = _gesture_angle(kind, times, start, rng, noise)
        if kind == "nod":
            pitch, yaw = pitch + own, yaw + other
        else:
            yaw, pitch = yaw + own, pitch + other
        events.append((1 if kind == "nod" else -1, start, end))
        phases.append((kind, start, end))
        phases.append(("still", end, end + seconds))
    wander = np.cumsum(
        rng.normal(
            0.0, noise.drift * np.sqrt(np.diff(times, prepend=0.0))[:, None], (times.size, 2)
        ),
        axis=0,
    )
    x = NOSE_DEPTH * np.sin(yaw) + wander[:, 0] + rng.normal(0.0, noise.tracking, times.size)
    y = NOSE_DEPTH * np.sin(pitch) + wander[:, 1] + rng.normal(0.0, noise.tracking, times.size)
    return HeadTrace(times, x, y, events, phases)


def _frame_times(duration: float, rng: np.random.Generator, noise: HeadNoise) -> np.ndarray:
    interval = 1.0 / noise.fps
    n = int(duration / interval * 1.5) + 2
    steps = interval * np.clip(1.0 + rng.normal(0.0, noise.frame_jitter, n), 0.3, None)
    times = np.cumsum(steps) - steps[0]
    times = times[times <= duration]
    kept = rng.random(times.size) >= noise.dropped
    kept[0] = True
    return times[kept]
