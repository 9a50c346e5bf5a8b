"""A push by contact: a kinematic rod comes down behind a ring and shoves it along the board.

The rod (MuJoCo mocap body ``pusher``, radius :data:`~autosurg.sim.model.PUSHER_RADIUS`,
touching only rings) waits out of view. A push of ``distance`` along the unit direction
``u`` (board plane) of a ring centred at ``c``: the rod appears :data:`APPROACH_HEIGHT`
above the point ``c - (R + r + rod radius + GAP) u``, comes down to the tube's height, moves
``distance + GAP`` along ``u`` at :data:`PUSH_SPEED` (so the ring slides about ``distance``),
rises and is parked again. Its pose is set every physics step.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from autosurg.world.scene import (
    BOARD_SIZE,
    MIN_RING_PEG_CLEARANCE,
    MIN_RING_SPACING,
    RING_MAJOR_RADIUS,
    RING_TUBE_RADIUS,
)

from .model import PUSHER_PARK, PUSHER_RADIUS

if TYPE_CHECKING:
    import mujoco

#: Gap between the rod and the tube before the push (m), push speed (m/s), rod height
#: above the board while pushing (centre, m), approach height (m) and vertical speed (m/s).
GAP = 0.001
PUSH_SPEED = 0.06
PUSH_Z = 0.0045
APPROACH_HEIGHT = 0.03
VERTICAL_SPEED = 0.3


class Pusher:
    """The pusher rod of a MuJoCo model (``mocap_pos`` row ``mocap_id``)."""

    def __init__(self, data: mujoco.MjData, mocap_id: int) -> None:
        self.data, self.mocap_id = data, mocap_id
        self._path: list[tuple[float, np.ndarray]] = []

    @property
    def busy(self) -> bool:
        """A push is in progress."""
        return bool(self._path)

    @staticmethod
    def start_point(centre: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Where the rod's axis starts (x, y) behind a ring centred at ``centre`` (2,) pushed along ``direction`` (2,)."""
        return np.asarray(centre[:2], float) - (RING_MAJOR_RADIUS + RING_TUBE_RADIUS + PUSHER_RADIUS + GAP) * direction

    def start(self, centre: np.ndarray, direction: np.ndarray, distance: float, t: float) -> None:
        """Plan a push of the ring centred at ``centre`` (3,) by ``distance`` (m) along
        ``direction`` (2,), unit, starting at simulated time ``t``."""
        u = np.asarray(direction, float)
        a = self.start_point(centre, u)
        b = a + (distance + GAP) * u
        high, low = PUSH_Z + APPROACH_HEIGHT, PUSH_Z
        down = APPROACH_HEIGHT / VERTICAL_SPEED
        across = (distance + GAP) / PUSH_SPEED
        self._path = [
            (t, np.array([a[0], a[1], high])),
            (t + down, np.array([a[0], a[1], low])),
            (t + down + across, np.array([b[0], b[1], low])),
            (t + 2 * down + across, np.array([b[0], b[1], high])),
        ]
        self.data.mocap_pos[self.mocap_id] = self._path[0][1]

    def step(self, t: float) -> None:
        """Set the rod's position for simulated time ``t`` (parks it after the last waypoint)."""
        if not self._path:
            return
        times = [w[0] for w in self._path]
        if t >= times[-1]:
            self._path = []
            self.data.mocap_pos[self.mocap_id] = PUSHER_PARK
            return
        k = max(0, int(np.searchsorted(times, t, side="right")) - 1)
        (t0, p0), (t1, p1) = self._path[k], self._path[k + 1]
        s = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        self.data.mocap_pos[self.mocap_id] = p0 + s * (p1 - p0)


def clear_push_direction(
    centre: np.ndarray,
    distance: float,
    rng: np.random.Generator,
    others: list[np.ndarray],
    pegs: list[np.ndarray],
    tries: int = 64,
) -> np.ndarray | None:
    """A unit direction (2,) drawn from ``rng`` along which a ring centred at ``centre`` (3,)
    can be pushed ``distance`` (m): it stays on the board, its path keeps the scenarios' peg
    clearance from every peg (2,) and ring spacing from the ``others`` (2,), and the rod does
    not come down on another ring; None after ``tries`` draws."""
    c = np.asarray(centre, float)[:2]
    hx = BOARD_SIZE[0] / 2 - RING_MAJOR_RADIUS - RING_TUBE_RADIUS
    hy = BOARD_SIZE[1] / 2 - RING_MAJOR_RADIUS - RING_TUBE_RADIUS
    path = np.linspace(0.0, 1.0, 9)
    for _ in range(tries):
        th = rng.uniform(0, 2 * np.pi)
        u = np.array([np.cos(th), np.sin(th)])
        xy = c + distance * u
        if abs(xy[0]) > hx or abs(xy[1]) > hy:
            continue
        centres = c[None] + (distance * path)[:, None] * u[None]
        if any(np.min(np.linalg.norm(centres - np.asarray(p), axis=1)) < MIN_RING_PEG_CLEARANCE for p in pegs):
            continue
        if any(np.min(np.linalg.norm(centres - o, axis=1)) < MIN_RING_SPACING for o in others):
            continue
        rod = Pusher.start_point(c, u)
        if any(np.linalg.norm(rod - o) < RING_MAJOR_RADIUS + 2 * RING_TUBE_RADIUS + 0.004 for o in others):
            continue  # the rod would come down on another ring
        return u
    return None


__all__ = ["APPROACH_HEIGHT", "GAP", "PUSH_SPEED", "PUSH_Z", "Pusher", "clear_push_direction"]
