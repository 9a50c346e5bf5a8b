"""The debugging oracle reports rings the way perception does."""

from __future__ import annotations

import mujoco
import numpy as np

from autosurg.execution.sensing import OracleSensor
from autosurg.sim import SimWorld
from autosurg.world import parse_scenario
from test_execution_cli import ONE_RING


def test_the_oracle_gives_a_flipped_ring_an_upward_normal():
    # a ring that fell upside down (its body z axis down) is the same ring: perception's
    # normal points up, and so must the oracle's, or SA's grasp approaches from below and
    # finds the ring out of every arm's reach (seen when the yellow ring of scenario a fell)
    world = SimWorld(parse_scenario(ONE_RING, source="one"))
    qadr = world._ring_qadr["blue"]
    world.data.qpos[qadr + 3 : qadr + 7] = [0.0, 1.0, 0.0, 0.0]  # half a turn about x
    mujoco.mj_forward(world.model, world.data)
    assert world.ring_transform("blue")[2, 2] < -0.99
    sighting = OracleSensor(world).sense(world.time)["blue"]
    assert sighting.normal[2] > 0.99
    assert np.allclose(sighting.centre, world.ring_transform("blue")[:3, 3])
