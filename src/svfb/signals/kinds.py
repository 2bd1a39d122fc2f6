"""What a kind of raw guidance signal must provide, and the glyph palette as one kind.

A signal kind turns one raw observation (a stroke, a button press, later a spoken word)
into a fixed-length feature vector and measures distances between such vectors. The
groundings in :mod:`svfb.signals.grounding` need nothing else.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from svfb.errors import SignalError


@runtime_checkable
class SignalKind(Protocol):
    """A modality of guidance signals.

    ``features`` validates and converts one raw signal, raising :class:`SignalError` (a
    one-line message) on anything malformed; ``distances`` compares one feature vector
    with many. Distances are non-negative; ``inf`` means "never the same gesture".
    """

    name: str
    feature_size: int

    def features(self, raw: Any) -> np.ndarray:
        """The feature vector (float64 ``[feature_size]``) of one raw signal."""
        ...

    def distances(self, query: np.ndarray, exemplars: np.ndarray) -> np.ndarray:
        """Distances (float64 ``[M]``) from ``query`` to each row of ``exemplars`` ``[M, F]``."""
        ...


class GlyphKind:
    """The glyph palette: a press of button ``i`` is the exact symbol ``i``.

    Two presses are the same gesture exactly when they are the same button, so any
    grounding over this kind reproduces the symbolic signals of the paper.
    """

    name = "glyphs"
    feature_size = 1

    def __init__(self, n_glyphs: int) -> None:
        if n_glyphs < 1:
            raise SignalError(f"a glyph palette needs at least one glyph, got {n_glyphs}")
        self.n_glyphs = int(n_glyphs)

    def features(self, raw: Any) -> np.ndarray:
        if isinstance(raw, bool) or not isinstance(raw, int | np.integer):
            raise SignalError(f"a glyph press must be an integer index, got {type(raw).__name__}")
        if not 0 <= int(raw) < self.n_glyphs:
            raise SignalError(f"glyph {raw} is out of range (0..{self.n_glyphs - 1})")
        return np.array([float(raw)])

    def distances(self, query: np.ndarray, exemplars: np.ndarray) -> np.ndarray:
        return np.where(exemplars[:, 0] == query[0], 0.0, np.inf)
