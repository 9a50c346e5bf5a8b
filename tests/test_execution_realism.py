"""Episodes in the simulator's error model: calibration at start, the calibrated camera,
the hand-over under jaw bodies, the safety monitor on the instrument's true geometry."""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.execution.log import EpisodeLog
from autosurg.execution.monitor import GroundTruthMonitor
from autosurg.sim import SimWorld
from autosurg.sim.layout import tool_down_pose
from autosurg.world import Pose, load_scenario


def _tool_peg_contacts(world, arm: str, peg: str) -> int:
    """MuJoCo's own contacts between the arm's instrument geoms and the peg (independent of
    the monitor's distance query)."""
    import mujoco

    m, d = world.model, world.data
    peg_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"peg_{peg}")
    tool = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{arm}_{g}") for g in ("shaft", "wrist", "jaw_a", "jaw_b")}
    return sum(1 for c in d.contact[: d.ncon] if {c.geom1, c.geom2} & tool and peg_id in (c.geom1, c.geom2))


@pytest.mark.parametrize("lateral_mm, touches", [(5.0, True), (7.5, False)])
def test_monitor_counts_the_instruments_real_peg_contacts(lateral_mm, touches):
    # PSM1's tool, 3 mm over the board, sweeps past the grey1 peg with its axis 5 mm from
    # the peg's: the jaws and the axis stay clear (the old stand-in, a 30 mm segment on the
    # tool axis with a 0.7 mm radius, saw no contact), but the 3.5 mm wrist sphere 19 mm up
    # brushes the peg; 7.5 mm off, nothing touches
    world = SimWorld(load_scenario("c"), seed=0, realism="ideal-contact")
    monitor = GroundTruthMonitor(world, EpisodeLog(None))
    x, y = world.scenario.pegs["grey1"]
    start, end = np.array([x - 0.012, y - lateral_mm / 1000, 0.003]), np.array([x + 0.012, y - lateral_mm / 1000, 0.003])
    arm = world.arms["psm1"]
    arm.servo_pose(Pose.from_matrix(tool_down_pose(start, 0.0)))
    world.step(1.5)
    seen = 0
    for s in np.linspace(0.0, 1.0, 300):
        arm.servo_pose(Pose.from_matrix(tool_down_pose((1 - s) * start + s * end, 0.0)))
        world.step(control_steps=1)
        monitor(None)
        seen += _tool_peg_contacts(world, "psm1", "grey1")
    assert (seen > 0) == touches
    assert bool([c for c in monitor.peg_contacts if c[1:] == ("psm1", "grey1")]) == touches
    if touches:
        assert monitor.min_peg_clearance < 1e-4
    else:
        assert monitor.min_peg_clearance > 5e-4
