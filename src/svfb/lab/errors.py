"""Errors of the lab's optional parts: a feature whose extra is not installed."""

from __future__ import annotations

from svfb.errors import UserError


class MissingExtraError(UserError):
    """A flag that needs an optional dependency (``pip install 'svfb[lab]'``) that is absent."""
