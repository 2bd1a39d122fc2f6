"""Raw guidance signals: signal kinds (strokes, hand poses, glyphs), grounding, simulated teachers."""

from svfb.signals.drawing_teacher import DrawingNoise, DrawingTeacher
from svfb.signals.grounding import FeedbackGrounding, OnlineClustering, Reading
from svfb.signals.hand_poses import HandPose, HandPoseKind, HoldSegmenter
from svfb.signals.kinds import GlyphKind, SignalKind
from svfb.signals.posing_teacher import PosingNoise, PosingTeacher
from svfb.signals.strokes import Stroke, StrokeKind

__all__ = [
    "DrawingNoise",
    "DrawingTeacher",
    "FeedbackGrounding",
    "GlyphKind",
    "HandPose",
    "HandPoseKind",
    "HoldSegmenter",
    "OnlineClustering",
    "PosingNoise",
    "PosingTeacher",
    "Reading",
    "SignalKind",
    "Stroke",
    "StrokeKind",
]
