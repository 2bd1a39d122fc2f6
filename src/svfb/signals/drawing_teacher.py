"""The simulated drawing teacher: which shape it draws for which action, and how sloppily.

Each run deals the teacher a random assignment of distinct shapes to actions (with
``synonyms`` shapes per action if asked). Every stroke is the assigned shape with noise:
size, tilt, jitter on every point, a point count and a drawing speed, a rare sloppy
stroke, and a drift of each shape's tilt and slant as the session goes on.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from svfb.errors import ConfigError
from svfb.signals.shapes import SHAPE_NAMES, SHAPES
from svfb.signals.strokes import Stroke, resample


@dataclass(frozen=True)
class DrawingNoise:
    """How a simulated teacher's strokes differ from their shape. The defaults are level 1."""

    jitter: float = 0.03
    """Standard deviation of the noise on every point, as a share of the stroke's size."""
    scale: float = 0.25
    """Standard deviation of the log of a stroke's size (0.25: about ±25%)."""
    rotation: float = 8.0
    """Standard deviation of a stroke's tilt, in degrees."""
    min_points: int = 12
    """Fewest points a stroke is sampled with."""
    max_points: int = 60
    """Most points a stroke is sampled with."""
    speed: float = 0.3
    """Standard deviation of the log of the speed-up along the stroke (uneven point spacing)."""
    drift: float = 6.0
    """How far (degrees of tilt, and percent of slant) each shape drifts per 100 strokes."""
    sloppy: float = 0.03
    """Probability that a stroke is sloppy: its jitter, tilt and slant are three times larger."""

    def validate(self) -> None:
        for name in ("jitter", "scale", "rotation", "speed", "drift"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"drawing noise: {name} must be non-negative")
        if not 0.0 <= self.sloppy <= 1.0:
            raise ConfigError("drawing noise: sloppy must be a probability in [0, 1]")
        if not 2 <= self.min_points <= self.max_points:
            raise ConfigError("drawing noise: need 2 <= min_points <= max_points")

    def at_level(self, level: float) -> DrawingNoise:
        """This noise with every knob scaled by ``level`` (0: clean strokes; point counts kept)."""
        if not level >= 0.0:
            raise ConfigError(f"a noise level must be non-negative, got {level}")
        return replace(
            self,
            jitter=self.jitter * level,
            scale=self.scale * level,
            rotation=self.rotation * level,
            speed=self.speed * level,
            drift=self.drift * level,
            sloppy=min(1.0, self.sloppy * level),
        )


_DENSE = 128  # points each template is resampled to before a stroke is drawn from it


class DrawingTeacher:
    """One run's drawing teacher.

    Args:
        n_actions: the task's number of actions.
        rng: the run's generator; the shape assignment and every stroke come from it.
        noise: how sloppy the strokes are.
        synonyms: distinct shapes per action; each stroke picks one of them at random.
        shapes: the shape library to draw from (default: all of :data:`SHAPES`).
    """

    def __init__(
        self,
        n_actions: int,
        rng: np.random.Generator,
        noise: DrawingNoise = DrawingNoise(),
        synonyms: int = 1,
        shapes: tuple[str, ...] = SHAPE_NAMES,
    ) -> None:
        noise.validate()
        if synonyms < 1:
            raise ConfigError(f"synonyms must be at least 1, got {synonyms}")
        needed = n_actions * synonyms
        if needed > len(shapes):
            raise ConfigError(
                f"{n_actions} actions x {synonyms} synonyms need {needed} shapes; the library has {len(shapes)}"
            )
        self.rng = rng
        self.noise = noise
        self.n_actions = n_actions
        chosen = rng.permutation(len(shapes))[:needed]
        self.shape_of: list[list[str]] = [
            [shapes[chosen[a * synonyms + k]] for k in range(synonyms)] for a in range(n_actions)
        ]
        self._templates = {name: resample(SHAPES[name], _DENSE) - 0.5 for name in shapes}
        # Each shape drifts its own way: a direction for its tilt and for its slant.
        self._drift_direction = {name: rng.choice([-1.0, 1.0], size=2) for name in shapes}
        self.strokes_drawn = 0

    def shape_for(self, action: int) -> tuple[int, str]:
        """Which of the action's synonyms the next stroke uses: (synonym index, shape name)."""
        synonyms = self.shape_of[action]
        k = int(self.rng.integers(len(synonyms))) if len(synonyms) > 1 else 0
        return k, synonyms[k]

    def draw(self, shape: str) -> Stroke:
        """A noisy stroke of ``shape``, in pixels of a 300-pixel pad, with timestamps."""
        noise, rng = self.noise, self.rng
        sloppiness = 3.0 if noise.sloppy > 0.0 and rng.random() < noise.sloppy else 1.0
        progress = self.strokes_drawn / 100.0
        self.strokes_drawn += 1
        tilt_drift, slant_drift = self._drift_direction[shape] * noise.drift * progress
        angle = np.radians(rng.normal(0.0, noise.rotation * sloppiness) + tilt_drift)
        slant = slant_drift / 100.0 + rng.normal(0.0, 0.05 * sloppiness) * (noise.rotation > 0)
        size = 160.0 * np.exp(rng.normal(0.0, noise.scale))
        n = int(rng.integers(noise.min_points, noise.max_points + 1))
        # Uneven speed: the pen slows down or speeds up along the stroke.
        warp = np.exp(rng.normal(0.0, noise.speed))
        along = np.linspace(0.0, 1.0, n) ** warp
        template = self._templates[shape]
        index = along * (len(template) - 1)
        lo = np.minimum(index.astype(int), len(template) - 2)
        frac = (index - lo)[:, None]
        path = template[lo] * (1 - frac) + template[lo + 1] * frac
        path = path @ np.array([[1.0, 0.0], [slant, 1.0]])
        c, s = np.cos(angle), np.sin(angle)
        path = path @ np.array([[c, s], [-s, c]])
        points = 150.0 + size * path + rng.normal(0.0, noise.jitter * sloppiness * size, (n, 2))
        times = np.cumsum(np.full(n, 1.0 / 60.0)) - 1.0 / 60.0
        return Stroke(points, times)

    def draw_for(self, action: int) -> tuple[Stroke, str]:
        """A stroke meaning ``action`` and the shape it was drawn from."""
        _, shape = self.shape_for(action)
        return self.draw(shape), shape
