"""The coffee robot (thesis Sec. 4.1.1, Fig. 4.1; Boutilier, Dearden & Goldszmidt 2000).

## Description
A robot in the office brings coffee from the coffee shop to its owner. When it rains the
robot gets wet going outside unless it has taken the umbrella first.

## Action Space
- 0: ``Move``: go to the other location (succeeds with ``move_success``).
- 1: ``GetUmbrella``: take the umbrella; works in the office only.
- 2: ``DeliverCoffee``: give the coffee to the owner; works in the office when the robot
  has coffee, and succeeds with ``deliver_success`` (0.8, thesis).
- 3: ``BuyCoffee``: buy coffee; works in the shop only.

An action that does not work leaves the state unchanged.

## Observation Space
Six variables in the thesis order ``HOC, HRC, U, W, L, R`` (HasOwnerCoffee,
HasRobotCoffee, HasRobotUmbrella, IsRobotWet, Location, IsItRaining). ``L`` has values
``office, shop``; the others ``False, True``. All 64 combinations are valid states.

## Rewards
On the step that gives the owner coffee: 1.0 if the robot is dry, 0.9 if it is wet
(Fig. 4.1(a); the tree tests ``HOC`` and ``W`` of the next state). 0 otherwise.

## Starting State
In the office with nothing (HOC, HRC, U, W false); rain true with probability
``rain_probability`` (0.5: "IsItRaining can take both values").

## Episode End
When the owner has coffee (HOC true).

## Dynamics (from Boutilier et al. 2000 / the SPUDD coffee problem; not in the thesis)
- ``Move`` flips L with probability ``move_success``; the robot gets wet (W becomes
  true) when it is raining and it has no umbrella, whether or not the move succeeds (it
  went outside). W never becomes false again.
- ``GetUmbrella`` in the office sets U; ``BuyCoffee`` in the shop sets HRC.
- ``DeliverCoffee`` in the office with coffee sets HOC with probability
  ``deliver_success``; on failure the robot keeps its coffee and may try again.
- Rain never changes during an episode.

## Differences from other versions
The thesis fixes only the variables, actions, delivery success 0.8, the rewards, the end
and the start. SPUDD's ``coffee.dat`` moves with probability 0.9, has a state-based
reward (user has coffee, robot dry) and no terminal state; we default to deterministic
moves (the thesis names delivery as the only uncertain action).

With ``gamma = 0.9`` and deterministic moves, the umbrella policy (GetUmbrella, Move,
BuyCoffee, Move, DeliverCoffee) and the no-umbrella policy (Move, BuyCoffee, Move,
DeliverCoffee) **tie exactly** from the rainy start: 0.9^4 * 1.0 = 0.9^3 * 0.9, both
times 0.8 / (1 - 0.2 * 0.9). Greedy policies then depend on tie-breaking.

## Arguments
``move_success=1.0``, ``deliver_success=0.8``, ``rain_probability=0.5``, ``gamma=0.9``.
"""

from __future__ import annotations

from fest.domains.base import FactoredEnv, check_number
from fest.models.factored import ActionDBN, FactoredMDP, Tree, Variable

__all__ = ["CoffeeEnv"]

BINARY = (False, True)


class CoffeeEnv(FactoredEnv):
    """The coffee robot (see the module docstring for actions, rewards and options)."""

    def __init__(self, move_success: float = 1.0, deliver_success: float = 0.8,
                 rain_probability: float = 0.5, gamma: float = 0.9) -> None:
        move_p = check_number("move_success", move_success, 0.0, 1.0)
        deliver_p = check_number("deliver_success", deliver_success, 0.0, 1.0)
        rain_p = check_number("rain_probability", rain_probability, 0.0, 1.0)
        HOC, HRC, U, W = (Variable(n, BINARY) for n in ("HOC", "HRC", "U", "W"))
        L, R = Variable("L", ("office", "shop")), Variable("R", BINARY)
        variables = [HOC, HRC, U, W, L, R]

        def other(loc: str) -> str:
            return "shop" if loc == "office" else "office"

        def bern(p: float) -> dict:
            return {True: p, False: 1.0 - p}

        move = ActionDBN("Move", {
            "L": Tree.from_function([L], lambda s: {other(s["L"]): move_p,
                                                    s["L"]: 1.0 - move_p}),
            "W": Tree.from_function([W, R, U], lambda s: {
                s["W"] or (s["R"] and not s["U"]): 1.0}),
        })
        get_umbrella = ActionDBN("GetUmbrella", {"U": Tree.from_function(
            [L, U], lambda s: {s["U"] or s["L"] == "office": 1.0})})
        deliver = ActionDBN("DeliverCoffee", {"HOC": Tree.from_function(
            [HOC, L, HRC], lambda s: {True: 1.0} if s["HOC"] else
            bern(deliver_p) if s["L"] == "office" and s["HRC"] else {False: 1.0})})
        buy = ActionDBN("BuyCoffee", {"HRC": Tree.from_function(
            [L, HRC], lambda s: {s["HRC"] or s["L"] == "shop": 1.0})})
        # Fig. 4.1(a): delivered dry 1.0, delivered wet 0.9
        reward = Tree.from_function(
            [HOC, W], lambda s: (0.9 if s["W"] else 1.0) if s["HOC"] else 0.0, time="t+1")
        start = [((0, 0, 0, 0, 0, 0), 1.0 - rain_p), ((0, 0, 0, 0, 0, 1), rain_p)]
        done = Tree.from_function([HOC], lambda s: s["HOC"])   # the owner has coffee
        fmdp = FactoredMDP(variables, ["Move", "GetUmbrella", "DeliverCoffee", "BuyCoffee"],
                           [move, get_umbrella, deliver, buy], reward, gamma,
                           terminal=done, initial=start)
        super().__init__(fmdp, "coffee", {"move_success": move_success,
                                          "deliver_success": deliver_success,
                                          "rain_probability": rain_probability,
                                          "gamma": gamma})
