"""Two rooms joined by one door (thesis Sec. 4.1.1, Fig. 4.2).

## Description
A 9x9 grid divided vertically into two equal rooms by a wall with a single door cell:
the bottleneck. The agent starts in the top-left cell S = (1, 1) and must reach the
bottom-right cell G = (9, 9). Default map (``#`` wall, ``D`` door)::

    y=1  S . . . # . . . .
    y=2  . . . . # . . . .
    y=3  . . . . # . . . .
    y=4  . . . . # . . . .
    y=5  . . . . D . . . .
    y=6  . . . . # . . . .
    y=7  . . . . # . . . .
    y=8  . . . . # . . . .
    y=9  . . . . # . . . G
        x=1     x=5     x=9

## Action Space
``north`` (y - 1), ``south`` (y + 1), ``east`` (x + 1), ``west`` (x - 1).

## Observation Space
Two variables ``x, y`` with values 1..9; x grows to the right and **y grows downwards**
(S = (1, 1) is drawn top left, G = (9, 9) bottom right). With ``wall="cells"`` the eight
wall cells of column 5 are invalid states (73 valid states); with ``wall="thin"`` all 81
cells are valid.

## Transitions (``slip="diagonal"``, the default)
The intended component of a move (e.g. y - 1 for north) always applies unless it is
blocked (grid edge or wall), in which case that coordinate stays. With probability
``success`` (0.8) the other coordinate stays; otherwise it moves by -1 or +1 with
``(1 - success) / 2`` each, so the agent lands on one of the two diagonal cells next to
the intended one ("the agent will go to one of the diagonal cells"). This sideways
component is checked in the row (column) reached by the intended component and is
blocked on its own (that coordinate stays). Blocking per coordinate keeps x' and y'
independent given the state, as the thesis' DBNs without synchronic arcs require; a rule
"blocked diagonal = stay put" would couple them.

With ``slip="stay"`` a move succeeds with ``success`` and otherwise leaves the agent in
place.

## Rewards
-0.01 per move (``step_reward``), except the move that reaches G, which gives 1.0
(``goal_reward``).

## Starting State
(1, 1).

## Episode End
On reaching G (terminal).

## Arguments
``door=5`` (the door's row), ``wall="cells"`` (column 5 is wall cells, the rooms are 4
columns each) or ``"thin"`` (a thin wall between columns 4 and 5, rooms of 4 and 5
columns), ``success=0.8``, ``slip="diagonal"`` or ``"stay"``, ``step_reward=-0.01``,
``goal_reward=1.0``, ``gamma=0.9``.
"""

from __future__ import annotations

from fest.checks import is_int
from fest.domains.base import FactoredEnv, check_number
from fest.errors import InvalidModelError
from fest.models.factored import ActionDBN, FactoredMDP, Tree, Variable

__all__ = ["MOVES", "SIZE", "RoomEnv"]

#: Width and height of the grid.
SIZE = 9
#: action -> (dx, dy); y grows downwards
MOVES = {"north": (0, -1), "south": (0, 1), "east": (1, 0), "west": (-1, 0)}
WALL_X = 5


class RoomEnv(FactoredEnv):
    """The two-room grid (see the module docstring for the map, rules and options)."""

    #: y grows downwards on the thesis' drawing (S = (1, 1) top left): drawings follow it.
    y_down = True

    def __init__(self, door: int = 5, wall: str = "cells", success: float = 0.8,
                 slip: str = "diagonal", step_reward: float = -0.01, goal_reward: float = 1.0,
                 gamma: float = 0.9) -> None:
        if not is_int(door) or not 1 <= door <= SIZE:
            raise InvalidModelError(f"option door={door!r} must be a row in 1..{SIZE}")
        if wall not in ("cells", "thin"):
            raise InvalidModelError(f"option wall={wall!r} must be 'cells' or 'thin'")
        if slip not in ("diagonal", "stay"):
            raise InvalidModelError(f"option slip={slip!r} must be 'diagonal' or 'stay'")
        p = check_number("success", success, 0.0, 1.0)
        step_r = check_number("step_reward", step_reward)
        goal_r = check_number("goal_reward", goal_reward)
        self.door, self.wall = door, wall

        x = Variable("x", tuple(range(1, SIZE + 1)))
        y = Variable("y", tuple(range(1, SIZE + 1)))
        dbns = []
        for action, (dx, dy) in MOVES.items():
            def cpt(s: dict, axis: int, dx: int = dx, dy: int = dy) -> dict:
                return self._next_coordinate(s["x"], s["y"], dx, dy, axis, p, slip)
            dbns.append(ActionDBN(action, {
                "x": Tree.from_function([x, y], lambda s, cpt=cpt: cpt(s, 0)),
                "y": Tree.from_function([y, x], lambda s, cpt=cpt: cpt(s, 1))}))
        reward = Tree.from_function(
            [x, y], lambda s: goal_r if (s["x"], s["y"]) == (SIZE, SIZE) else step_r,
            time="t+1")
        done = Tree.from_function([x, y], lambda s: (s["x"], s["y"]) == (SIZE, SIZE))
        cells = Tree.from_function([x, y], lambda s: self.is_open(s["x"], s["y"]))
        fmdp = FactoredMDP([x, y], list(MOVES), dbns, reward, gamma, terminal=done,
                           initial=[((0, 0), 1.0)], valid=cells)
        super().__init__(fmdp, "room", {"door": door, "wall": wall, "success": success,
                                        "slip": slip, "step_reward": step_reward,
                                        "goal_reward": goal_reward, "gamma": gamma})

    def is_open(self, x: int, y: int) -> bool:
        """True if cell (x, y) is inside the grid and not a wall cell."""
        inside = 1 <= x <= SIZE and 1 <= y <= SIZE
        return inside and not (self.wall == "cells" and x == WALL_X and y != self.door)

    def can_move(self, x: int, y: int, dx: int, dy: int) -> bool:
        """True if one step (dx, dy) along one axis from open cell (x, y) is allowed."""
        if not self.is_open(x + dx, y + dy):
            return False
        crosses = dx != 0 and {x, x + dx} == {WALL_X - 1, WALL_X}
        return not (self.wall == "thin" and crosses and y != self.door)

    def _next_coordinate(self, x: int, y: int, dx: int, dy: int, axis: int, p: float,
                         slip: str) -> dict:
        # the CPT leaf of coordinate `axis` (0: x, 1: y) after move (dx, dy) from (x, y)
        if not self.is_open(x, y):  # wall cells are invalid states: any distribution will do
            return {(x, y)[axis]: 1.0}
        ok = self.can_move(x, y, dx, dy)
        x1, y1 = (x + dx, y + dy) if ok else (x, y)
        intended_axis = 0 if dx else 1
        if slip == "stay":
            here, there = (x, y)[axis], (x1, y1)[axis]
            return {here: 1.0} if here == there else {there: p, here: 1.0 - p}
        if axis == intended_axis:
            return {(x1, y1)[axis]: 1.0}
        dist = {(x1, y1)[axis]: p}
        for side in (-1, 1):
            sx, sy = (0, side) if intended_axis == 0 else (side, 0)
            land = (x1 + sx, y1 + sy) if self.can_move(x1, y1, sx, sy) else (x1, y1)
            dist[land[axis]] = dist.get(land[axis], 0.0) + (1.0 - p) / 2
        return dist
