"""The teaching console: a person teaches the robot in a browser (``svfb teach``).

``store`` keeps every event in SQLite, ``settings`` fix a session, ``replay`` rebuilds a
session from its events, ``live`` applies the teacher's commands to the learner, ``modes``
are the ways a teacher gives guidance (the palette, drawn strokes), ``server`` serves the
page in ``static/``.
What the page draws of the task comes from its view (:mod:`svfb.tasks.views`).
"""
