"""Joint moves between blocks, routed around the body.

Between two blocks of its own (a cell of the other robot in between) a robot
moves straight in joint space, as fast as its limits allow.  Straight in joint
space is not straight for the bell: from the end of a pass under a bumper to
the start of a pass on the roof the arm can swing through the body.  Measured
on the ``focus`` scene at 4 cm (2026-12-24, the halves replay with every
contact listed): 1080 of its 1139 body-contact samples came from just four
such moves, each starting at the last reached turn waypoint of a block.

``route_move`` checks the straight move and, where it touches, tries routes
through a few via configurations in turn (``Replayer`` makes them: the bell
backed off along its spray axis at both ends, the arm at its parking pose at
both ends' rail positions, or both) and keeps the first route that is free.
Nothing here knows PyBullet: the contact test is a callable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np


def segment_samples(q0: np.ndarray, q1: np.ndarray, step: float) -> np.ndarray:
    """(k, dof) configurations along the straight joint move from ``q0`` to ``q1``, ``q0`` excluded and
    ``q1`` included, so that no joint moves more than ``step`` between two of them (``q0`` included).

    >>> segment_samples(np.array([0.0, 0.0]), np.array([0.3, 0.05]), 0.1).round(3).tolist()
    [[0.1, 0.017], [0.2, 0.033], [0.3, 0.05]]
    """
    if not step > 0:
        raise ValueError(f"segment_samples: step must be > 0, got {step}")
    q0 = np.asarray(q0, float)
    q1 = np.asarray(q1, float)
    k = max(int(math.ceil(float(np.max(np.abs(q1 - q0), initial=0.0)) / step - 1e-12)), 1)
    f = np.arange(1, k + 1, dtype=float)[:, None] / k
    return q0 + f * (q1 - q0)


def path_is_free(path: Sequence[np.ndarray], collides: Callable[[np.ndarray], bool], step: float) -> bool:
    """True when no sample of the joint path through ``path`` (configurations in order, at least two)
    touches: ``collides(q)`` is False at every sample of every straight piece (``segment_samples``).
    The first configuration is not tested (it is where the robot already stands)."""
    for q0, q1 in zip(path[:-1], path[1:]):
        for q in segment_samples(q0, q1, step):
            if collides(q):
                return False
    return True


@dataclass(frozen=True)
class RoutedMove:
    """What ``route_move`` found: ``vias`` (the via configurations in order, empty for the straight
    move), ``free`` (the route is free of contact) and ``route`` (the index of the candidate taken,
    -1 for the straight move, None when none is free)."""

    vias: tuple[np.ndarray, ...]
    free: bool
    route: int | None


def route_move(q_from: np.ndarray, q_to: np.ndarray, candidates: Iterable[Sequence[np.ndarray]],
               collides: Callable[[np.ndarray], bool], step: float) -> RoutedMove:
    """The joint move from ``q_from`` to ``q_to``: straight when that is free, else through the first
    of ``candidates`` (each a sequence of via configurations, in the order the robot would pass them)
    whose whole path is free (``path_is_free``).  When none is, the straight move (``free`` False).
    ``candidates`` may be a generator: none is asked for when the straight move is free.

    >>> wall = lambda q: 0.4 < q[0] < 0.6 and q[1] < 0.5        # a wall the arm must go over
    >>> m = route_move(np.zeros(2), np.array([1.0, 0.0]), [[np.array([0.0, 1.0]), np.array([1.0, 1.0])]], wall, 0.05)
    >>> m.free, m.route, [v.tolist() for v in m.vias]
    (True, 0, [[0.0, 1.0], [1.0, 1.0]])
    """
    q_from = np.asarray(q_from, float)
    q_to = np.asarray(q_to, float)
    if path_is_free([q_from, q_to], collides, step):
        return RoutedMove((), True, -1)
    for k, vias in enumerate(candidates):
        path = [q_from, *[np.asarray(v, float) for v in vias], q_to]
        if path_is_free(path, collides, step):
            return RoutedMove(tuple(np.asarray(v, float) for v in vias), True, k)
    return RoutedMove((), False, None)
