"""What one episode of any learner reports: :class:`EpisodeResult` (one row of a run)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["EpisodeResult"]


@dataclass(frozen=True)
class EpisodeResult:
    """What one episode reports (one row of :func:`fest.experiments.runs.run`).

    Attributes
    ----------
    steps : int
        Primitive actions taken.
    reward : float
        Sum of the rewards (undiscounted).
    reward_per_step : float
        ``reward / steps`` (0 for an episode without steps).
    tree_size : int
        Units of the structure after this episode's update (0 without a structure).
    update_seconds : float
        Wall time of UPDATE-TREE after the episode (0 if it did not run).
    active_steps : int
        Steps whose action came from the structure: the activating step (a_M chosen by
        factored epsilon-greedy) and every step chosen by following the sequence.
    active_seconds : float
        Wall time of the structure look-ups made while active (activation and
        ``Cursor.next_action``).
    truncated : bool
        True if ``settings.max_steps`` ran out before a terminal state; such an episode is
        not added to the structure.
    """

    steps: int
    reward: float
    reward_per_step: float
    tree_size: int
    update_seconds: float
    active_steps: int
    active_seconds: float
    truncated: bool
