"""The gridworld of teach_a_gridworld.py with a picture: its ``render`` hook draws the room as SVG
for the teaching console.

Teach it by hand: svfb teach --task module:examples/gridworld_picture.py:build
"""

from svfb.tasks.custom import build_task

WALL = {(1, 2), (2, 2), (3, 2), (4, 2)}
CHARGER = (4, 4)
MOVES = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}
CELL = 40  # pixels


def draw(robot):
    """The room: walls dark, the charger green, the robot a blue disc."""
    squares = []
    for row in range(5):
        for col in range(5):
            fill = "#444" if (row, col) in WALL else "#7c7" if (row, col) == CHARGER else "#eee"
            squares.append(
                f'<rect x="{col * CELL}" y="{row * CELL}" width="{CELL}" height="{CELL}"'
                f' fill="{fill}" stroke="#999"/>'
            )
    x, y = robot[1] * CELL + CELL // 2, robot[0] * CELL + CELL // 2
    robot_disc = f'<circle cx="{x}" cy="{y}" r="{CELL // 3}" fill="#36d"/>'
    size = 5 * CELL
    return f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {size} {size}" width="{size}" height="{size}">{"".join(squares)}{robot_disc}</svg>'


def build(time_limit=50):
    cells = [(row, col) for row in range(5) for col in range(5) if (row, col) not in WALL]

    def move(cell, action):
        row, col = cell[0] + MOVES[action][0], cell[1] + MOVES[action][1]
        return (row, col) if (row, col) in cells else cell

    return build_task(
        "gridworld",
        states=cells,
        actions=list(MOVES),
        transition=move,
        start_states=[(row, 0) for row in range(5)],
        is_goal=lambda cell: cell == CHARGER,
        time_limit=time_limit,
        render=draw,
    )
