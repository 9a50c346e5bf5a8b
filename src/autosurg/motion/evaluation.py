"""Accuracy figures of a learned gesture against its demonstrations.

Three numbers, all mean point-wise distances in millimetres over the demonstrations' own
timestamps, each demonstration replayed from its own start to its own goal with its own
duration (τ = duration), at 1 kHz:

* ``reproduction_error_mm``: a DMP learned from that single demonstration reproduces it
  (the accuracy of the bases, the learning and the integrator);
* ``batch_fit_error_mm``: the gesture's batch-learned DMP against the mean of the roto-dilated
  demonstrations mapped into each demonstration's frame (how well one weight fit represents
  what it was fitted to);
* ``demo_deviation_mm``: the gesture's batch DMP against each raw demonstration (the spread of
  the human executions that a single primitive cannot represent; not an error of the method).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from autosurg.world import Pose

from .demonstrations import Demonstration
from .dmp import CartesianDMP, DMPConfig
from .learning import clean_samples, resample
from .rotodilatation import roto_dilatation

DT = 1e-3


def _replay(dmp: CartesianDMP, d: Demonstration) -> np.ndarray:
    tr = dmp.open_loop(
        Pose(d.position[0], d.quaternion[0]),
        Pose(d.position[-1], d.quaternion[-1]),
        tau=d.duration,
        dt=DT,
        duration=d.duration,
    )
    tt = d.timestamps - d.timestamps[0]
    return np.stack([np.interp(tt, tr.t, tr.position[:, k]) for k in range(3)], axis=1)


def normalised_demonstration(d: Demonstration, rotation: str = "minimal", n: int = 201) -> np.ndarray:
    """Demonstration translated to 0 and roto-dilated to end at (1, 1, 1), on ``n`` normalised times (n, 3)."""
    t, y, q = clean_samples(d.timestamps, d.position, d.name, d.quaternion)
    r = resample(t, y, None, n)
    S = roto_dilatation(np.ones(3), r.x[-1] - r.x[0], rotation)
    return (r.x - r.x[0]) @ np.linalg.inv(S).T


def normalised_rollout(dmp: CartesianDMP, n: int = 201) -> np.ndarray:
    """The learned DMP from 0 to (1, 1, 1) with τ = 1, sampled at ``n`` normalised times (n, 3)."""
    tr = dmp.open_loop(Pose(np.zeros(3)), Pose(np.ones(3)), tau=1.0, dt=DT, duration=1.0)
    u = np.linspace(0, 1, n)
    return np.stack([np.interp(u, tr.t, tr.position[:, k]) for k in range(3)], axis=1)


def reproduction_errors(
    dmp: CartesianDMP, demos: Sequence[Demonstration], single_limit: int | None = None
) -> dict[str, float]:
    """The three figures of the module docstring (mm); ``single_limit`` caps the single-demo refits."""
    rot = dmp.config.rotation
    mean_norm = np.mean([normalised_demonstration(d, rot) for d in demos], axis=0)
    u = np.linspace(0, 1, mean_norm.shape[0])
    single, fit, spread = [], [], []
    cfg = DMPConfig(**{**dmp.config.__dict__})
    for i, d in enumerate(demos):
        ours = _replay(dmp, d)
        spread.append(np.linalg.norm(ours - d.position, axis=1).mean())
        S = roto_dilatation(np.ones(3), d.position[-1] - d.position[0], rot)
        tt = (d.timestamps - d.timestamps[0]) / d.duration
        target = d.position[0] + np.stack([np.interp(tt, u, mean_norm[:, k]) for k in range(3)], 1) @ S.T
        fit.append(np.linalg.norm(ours - target, axis=1).mean())
        if single_limit is None or i < single_limit:
            own = CartesianDMP(cfg, backend=dmp.backend).learn(d)
            single.append(np.linalg.norm(_replay(own, d) - d.position, axis=1).mean())
    return {
        "reproduction_error_mm": 1e3 * float(np.mean(single)),
        "batch_fit_error_mm": 1e3 * float(np.mean(fit)),
        "demo_deviation_mm": 1e3 * float(np.mean(spread)),
    }
