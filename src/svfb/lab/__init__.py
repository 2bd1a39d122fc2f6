"""``svfb lab``: user studies of teaching with many participants, from protocol to statistics.

Nothing here is imported by ``import svfb``; scipy, pyarrow, minari and pylsl are
imported only by the functions that need them.
"""
