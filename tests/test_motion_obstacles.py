"""Obstacle potentials: gradients against finite differences, and clearance from pegs."""

import functools
from collections.abc import Callable

import numpy as np
import pytest

from autosurg.motion import CartesianDMP, ObstacleSet, Superquadric, peg_obstacle, pegs_as_obstacles
from autosurg.world import InputError, Pose
from autosurg.world.scene import DEFAULT_PEGS, PEG_RADIUS


def _fd_grad(fun: Callable[[np.ndarray], float], x: np.ndarray, h: float = 1e-7) -> np.ndarray:
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (fun(x + e) - fun(x - e)) / (2 * h)
    return g


@pytest.mark.parametrize("eta", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("kind", ["static", "dynamic"])
def test_coupling_is_minus_the_gradient(kind: str, eta: float) -> None:
    rng = np.random.default_rng(7)
    obstacles = [
        Superquadric(
            np.array([0.01, -0.02, 0.01]),
            np.array([0.01, 0.02, 0.015]),
            np.array([1, 2, 3]),
            kind=kind,
            eta=eta,
            beta=2.5,
        ),
        peg_obstacle((0.0, 0.0), kind=kind, eta=eta),
        Superquadric(np.array([0.0, 0.0]), np.array([0.02, 0.01]), np.array([2, 1]), kind=kind, eta=eta),
    ]
    for ob in obstacles:
        d = ob.centre.size
        checked = 0
        while checked < 10:
            x = ob.centre + rng.uniform(-3, 3, d) * ob.axes
            C = ob.isopotential(x)
            if not (0.2 < C < 50):
                continue
            v = -(x - ob.centre) * rng.uniform(0.5, 2.0) + rng.normal(0, 0.002, d)  # mostly towards it
            grad = _fd_grad(functools.partial(ob.potential, v=v), x)
            phi = ob.coupling(x, v)
            scale = max(np.abs(grad).max(), 1e-12)
            assert np.allclose(phi, -grad, atol=1e-5 * scale, rtol=1e-4), (kind, eta, x)
            checked += 1


def test_dynamic_potential_is_zero_moving_away() -> None:
    ob = peg_obstacle((0.0, 0.0), kind="dynamic")
    x = np.array([0.01, 0.0, 0.01])
    assert ob.potential(x, np.array([0.1, 0.0, 0.0])) == 0.0
    assert np.allclose(ob.coupling(x, np.array([0.1, 0, 0])), 0.0)
    assert ob.potential(x, np.array([-0.1, 0.0, 0.0])) > 0


def test_inside_is_finite_and_pushes_out() -> None:
    ob = peg_obstacle((0.0, 0.0))
    phi = ob.coupling(np.array([0.001, 0.0, 0.01]), np.zeros(3))
    assert np.all(np.isfinite(phi)) and phi[0] > 0


@pytest.mark.parametrize("kind", ["static", "dynamic"])
def test_straight_line_through_a_peg_keeps_clearance(kind: str) -> None:
    u = np.linspace(0, 1, 201)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    a, b = np.array([-0.05, 0.0005, 0.01]), np.array([0.05, 0.0005, 0.01])
    pos = a + s[:, None] * (b - a)
    q = np.tile([1.0, 0, 0, 0], (201, 1))
    dmp = CartesianDMP().learn((u, pos, q))
    free = dmp.open_loop(Pose(a), Pose(b), tau=1.0)
    assert np.min(np.linalg.norm(free.position[:, :2], axis=1)) < PEG_RADIUS  # would hit it
    peg = peg_obstacle((0.0, 0.0), kind=kind)
    tr = dmp.open_loop(Pose(a), Pose(b), tau=1.0, obstacles=[peg])
    clearance = np.min(np.linalg.norm(tr.position[:, :2], axis=1)) - PEG_RADIUS
    assert clearance > 0.001
    assert tr.status == "converged" and np.linalg.norm(tr.position[-1] - b) < 5e-4


def test_eight_pegs_and_a_moved_obstacle() -> None:
    obs = ObstacleSet(pegs_as_obstacles(DEFAULT_PEGS))
    assert len(obs) == 8
    obs.move(0, np.array([0.0, 0.0, 0.0145]))
    assert np.allclose(obs.centres[0], [0.0, 0.0, 0.0145])
    with pytest.raises(InputError):
        obs.move(0, np.array([np.nan, 0, 0]))
    with pytest.raises(InputError):
        Superquadric(np.zeros(3), np.array([1.0, -1.0, 1.0]), np.ones(3))
    with pytest.raises(InputError):
        peg_obstacle((0.0,), 0.002, 0.025)  # type: ignore[arg-type]  # the wrong shape on purpose
