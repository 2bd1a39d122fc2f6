"""The teaching console: a person teaches the robot in a browser (``svfb teach``).

``store`` keeps every event in SQLite, ``replay`` rebuilds a session from them, ``live``
applies the teacher's commands to the learner, ``server`` serves the page in ``static/``.
What the page draws of the task comes from its view (:mod:`svfb.tasks.views`).
"""
