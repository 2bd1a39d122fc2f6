"""Raw guidance signals: signal kinds (strokes, glyphs), grounding, and a drawing teacher."""

from svfb.signals.drawing_teacher import DrawingNoise, DrawingTeacher
from svfb.signals.grounding import FeedbackGrounding, OnlineClustering, Reading
from svfb.signals.kinds import GlyphKind, SignalKind
from svfb.signals.strokes import Stroke, StrokeKind

__all__ = [
    "DrawingNoise",
    "DrawingTeacher",
    "FeedbackGrounding",
    "GlyphKind",
    "OnlineClustering",
    "Reading",
    "SignalKind",
    "Stroke",
    "StrokeKind",
]
