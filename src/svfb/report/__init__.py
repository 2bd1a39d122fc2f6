"""Figures (matplotlib) and markdown reports. Sits on top of the core; nothing in the core imports it."""
