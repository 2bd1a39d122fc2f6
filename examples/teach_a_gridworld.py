"""Define a new task in a few lines and teach it with SVFB (and, to compare, with feedback only).

A robot crosses a 5x5 room around a wall to the charger; it starts in any free cell of
the left column. Run: python examples/teach_a_gridworld.py
"""

from svfb import Experiment, make_learner, simulate
from svfb.metrics import run_metrics
from svfb.stats import summarize
from svfb.tasks.custom import build_task

WALL = {(1, 2), (2, 2), (3, 2), (4, 2)}
CHARGER = (4, 4)
MOVES = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}
cells = [(row, col) for row in range(5) for col in range(5) if (row, col) not in WALL]


def move(cell, action):
    row, col = cell[0] + MOVES[action][0], cell[1] + MOVES[action][1]
    return (row, col) if (row, col) in cells else cell  # bumping into a wall or the edge


task = build_task(
    "gridworld",
    states=cells,
    actions=list(MOVES),
    transition=move,
    start_states=[(row, 0) for row in range(5)],
    is_goal=lambda cell: cell == CHARGER,
    time_limit=50,
)

if __name__ == "__main__":
    print(task.describe())
    for learner in ("svfb", "fb"):
        record = simulate(Experiment(task, make_learner(learner), n_trials=100), n_runs=50, seed=0)
        metrics = run_metrics(record, task.undesired)
        signals = summarize(metrics.teaching_signals)
        print(
            f"{learner:>4}: {signals.n_converged}/{signals.n} runs converged;"
            f" median {signals.median:.0f} teaching signals (95% CI {signals.median_ci[0]:.0f}"
            f"-{signals.median_ci[1]:.0f}), at most {signals.maximum:.0f}"
        )
