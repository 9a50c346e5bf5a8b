"""Time laws: a primitive's path run as fast as an arm can track it.

A DMP's path does not depend on its temporal scaling τ (:mod:`.dmp`): the state evolves in
the normalised time ``u`` and only the speed along the path, the phase rate ``r = du/dt =
1/τ``, changes. Scaling one τ for a whole gesture is limited by the peak of the human's
velocity profile (about three times the mean in the synthetic demonstrations: a reaction
time, a hesitation, a lift); a time law instead chooses ``r(u)`` along the predicted path so
that every bound holds everywhere, and runs the slow parts of the demonstration faster:

* tip speed ``|x'(u)| r <= tip_speed`` (m/s);
* tip acceleration, normal part ``|x''(u)| r² <= tip_accel`` and tangential part
  ``|x'(u)| |dr/dt| <= tip_accel`` (m/s², each bounded separately);
* tool angular rate ``|θ'(u)| r <= tool_rate`` (rad/s);
* joint speeds ``|q_j'(u)| r <= joint_fraction · joint_speed_j`` when the joint values of
  the path are known (the arm's kinematics; the simulator rate-limits the set-points at
  2 rad/s outer joints, 0.1 m/s insertion, 4 rad/s wrist);
* ``r <= 1 / min_duration``: no gesture is shorter than ``min_duration``, which also bounds
  the start and the tail of a motion, where ``x' = 0``.

The law is the largest rate under these caps whose changes respect the tangential
acceleration bound, found by a forward and a backward pass over ``d(r²)/du = 2 dr/dt`` (the
time-optimal scaling along a fixed path, Bobrow et al. 1985, with a per-sample acceleration
budget). Lines (lifts, retreats) follow a minimum-jerk law instead, whose duration
:func:`line_duration` chooses from the same bounds.

Derivatives with respect to ``u`` are finite differences of the samples (``np.gradient``),
so a sampling step of about 0.01 in ``u`` (a hundred samples per gesture) is plenty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autosurg.world import InputError
from autosurg.world.rotations import quat_conj, quat_log, quat_mul

#: Peak velocity and acceleration of the minimum-jerk law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ per unit
#: of distance and duration: max ds/dτ = 15/8, max d²s/dτ² = 10/√3.
MIN_JERK_PEAK_SPEED = 1.875
MIN_JERK_PEAK_ACCEL = 10.0 / math.sqrt(3.0)
#: Smallest rate of a law, as a share of its largest cap (a motion never stalls).
MIN_RATE_SHARE = 1e-3


@dataclass(frozen=True)
class SpeedLimits:
    """Bounds a time law respects (see the module docstring).

    Attributes
    ----------
    tip_speed : m/s
    tip_accel : m/s²
    tool_rate : rad/s
    joint_speed : per-joint speed limits (rad/s, m/s for a prismatic joint) of the joint
        samples passed with a path, or None (Cartesian bounds only)
    joint_fraction : share of ``joint_speed`` a law may use (the rest is left for the
        servo's tracking and for goals that move while the motion runs)
    min_duration : s, shortest motion
    """

    tip_speed: float = 0.12
    tip_accel: float = 1.0
    tool_rate: float = 3.0
    joint_speed: tuple[float, ...] | None = None
    joint_fraction: float = 0.8
    min_duration: float = 0.25

    def __post_init__(self) -> None:
        for name in ("tip_speed", "tip_accel", "tool_rate", "min_duration"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"SpeedLimits.{name}: expected a positive number, got {v!r}.")
        if not (0 < self.joint_fraction <= 1):
            raise InputError(f"SpeedLimits.joint_fraction: expected a number in (0, 1], got {self.joint_fraction!r}.")
        if self.joint_speed is not None:
            js = np.asarray(self.joint_speed, dtype=float)
            if js.ndim != 1 or js.size == 0 or not np.all(np.isfinite(js)) or np.any(js <= 0):
                raise InputError(
                    f"SpeedLimits.joint_speed: expected positive per-joint limits, got {self.joint_speed!r}."
                )
            object.__setattr__(self, "joint_speed", tuple(float(v) for v in js))

    @property
    def max_rate(self) -> float:
        return 1.0 / self.min_duration


@dataclass(frozen=True)
class TimeLaw:
    """Phase rate ``rate (n,)`` (1/s) at normalised times ``u (n,)`` (increasing)."""

    u: np.ndarray
    rate: np.ndarray
    max_rate: float

    def rate_at(self, u: float) -> float:
        """The rate at ``u``; past the predicted path, ``max_rate`` (the motion's tail)."""
        if u >= self.u[-1]:
            return self.max_rate
        return float(np.interp(u, self.u, self.rate))

    @property
    def duration(self) -> float:
        """Seconds from ``u[0]`` to ``u[-1]``: each interval at constant acceleration of u,
        ``dt = 2 du / (r_i + r_i+1)``."""
        if self.u.size < 2:
            return 0.0
        return float(np.sum(2.0 * np.diff(self.u) / (self.rate[1:] + self.rate[:-1])))


def _angular_derivative(u: np.ndarray, q: np.ndarray) -> np.ndarray:
    """|dθ/du| (n,) of unit quaternions q (n, 4) sampled at u (n,)."""
    if len(u) < 2:
        return np.zeros(len(u))
    # quat_log gives the rotation vector (angle in [0, π], the short way round)
    ang = np.linalg.norm(quat_log(quat_mul(q[1:], quat_conj(q[:-1]))), axis=1) / np.diff(u)
    return np.concatenate([ang[:1], 0.5 * (ang[1:] + ang[:-1]), ang[-1:]])


def rate_caps(
    u: np.ndarray, x: np.ndarray, q: np.ndarray | None, limits: SpeedLimits, joints: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise largest rate (n,) allowed by the speed bounds and the normal acceleration,
    and the tangential speed demand ``|x'(u)|`` (n,) (m per unit u).

    Parameters
    ----------
    u : (n,) normalised times, increasing, n >= 2
    x : (n, 3) positions, m
    q : (n, 4) unit quaternions (w, x, y, z) or None
    joints : (n, k) joint values of the path, with ``limits.joint_speed`` of length k, or None
    """
    u = np.asarray(u, dtype=float)
    x = np.asarray(x, dtype=float)
    if u.ndim != 1 or u.size < 2 or x.shape != (u.size, 3) or np.any(np.diff(u) <= 0):
        raise InputError(
            f"rate_caps: expected increasing u (n,) with n >= 2 and positions (n, 3), got {u.shape} and {x.shape}."
        )
    tiny = 1e-12
    dx = np.gradient(x, u, axis=0)
    speed = np.linalg.norm(dx, axis=1)
    curv = np.linalg.norm(np.gradient(dx, u, axis=0), axis=1)
    cap = np.full(u.size, limits.max_rate)
    cap = np.minimum(cap, limits.tip_speed / np.maximum(speed, tiny))
    cap = np.minimum(cap, np.sqrt(limits.tip_accel / np.maximum(curv, tiny)))
    if q is not None:
        cap = np.minimum(cap, limits.tool_rate / np.maximum(_angular_derivative(u, np.asarray(q, float)), tiny))
    if joints is not None and limits.joint_speed is not None:
        jq = np.asarray(joints, dtype=float)
        js = np.asarray(limits.joint_speed) * limits.joint_fraction
        if jq.shape != (u.size, js.size):
            raise InputError(f"rate_caps: expected joint samples of shape ({u.size}, {js.size}), got {jq.shape}.")
        dq = np.abs(np.gradient(jq, u, axis=0))
        cap = np.minimum(cap, np.min(js[None] / np.maximum(dq, tiny), axis=1))
    # a rate is interpolated between samples: hold each to the caps on both sides of it
    cap[1:] = np.minimum(cap[1:], cap[:-1].copy())
    cap[:-1] = np.minimum(cap[:-1], cap[1:].copy())
    return cap, speed


def time_law(
    u: np.ndarray,
    x: np.ndarray,
    q: np.ndarray | None,
    limits: SpeedLimits,
    joints: np.ndarray | None = None,
    rate0: float | None = None,
) -> TimeLaw:
    """The fastest phase rate along a sampled path under ``limits`` (module docstring).

    ``rate0`` (1/s) is the rate the motion has now (a law recomputed while it runs starts
    from it); None lets the first sample take its cap (a motion starting at rest).
    """
    u = np.asarray(u, dtype=float)
    cap, speed = rate_caps(u, x, q, limits, joints)
    r2 = cap**2
    du = np.diff(u)
    # tangential acceleration budget per sample: d(r²)/du = 2 dr/dt <= 2 a / |x'|
    budget = 2.0 * limits.tip_accel / np.maximum(speed, 1e-9)
    if rate0 is not None:
        r2[0] = min(r2[0], float(rate0) ** 2)
    for i in range(1, u.size):
        r2[i] = min(r2[i], r2[i - 1] + budget[i - 1] * du[i - 1])
    for i in range(u.size - 2, -1, -1):
        r2[i] = min(r2[i], r2[i + 1] + budget[i + 1] * du[i])
    # a floor keeps a motion starting from rest (rate0 = 0) moving
    rate = np.sqrt(np.maximum(r2, (MIN_RATE_SHARE * float(cap.max())) ** 2))
    return TimeLaw(u, rate, limits.max_rate)


def line_duration(x: np.ndarray, q: np.ndarray | None, limits: SpeedLimits, joints: np.ndarray | None = None) -> float:
    """Duration (s) of a minimum-jerk motion along a path sampled uniformly in its path
    parameter σ ∈ [0, 1] (e.g. a straight line and a slerp), within ``limits``: the peak of
    each demand times the law's peak speed (or acceleration) factor.

    Parameters
    ----------
    x : (n, 3) positions at σ = linspace(0, 1, n), n >= 2
    q : (n, 4) quaternions or None
    joints : (n, k) joint values or None
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if x.ndim != 2 or n < 2 or x.shape[1] != 3:
        raise InputError(f"line_duration: expected positions of shape (n >= 2, 3), got {x.shape}.")
    sigma = np.linspace(0.0, 1.0, n)
    dx = float(np.max(np.linalg.norm(np.gradient(x, sigma, axis=0), axis=1)))
    T = [
        limits.min_duration,
        MIN_JERK_PEAK_SPEED * dx / limits.tip_speed,
        math.sqrt(MIN_JERK_PEAK_ACCEL * dx / limits.tip_accel),
    ]
    if q is not None:
        T.append(
            MIN_JERK_PEAK_SPEED * float(np.max(_angular_derivative(sigma, np.asarray(q, float)))) / limits.tool_rate
        )
    if joints is not None and limits.joint_speed is not None:
        dq = np.max(np.abs(np.gradient(np.asarray(joints, float), sigma, axis=0)), axis=0)
        T.append(MIN_JERK_PEAK_SPEED * float(np.max(dq / (np.asarray(limits.joint_speed) * limits.joint_fraction))))
    return float(max(T))


__all__ = [
    "MIN_JERK_PEAK_ACCEL",
    "MIN_JERK_PEAK_SPEED",
    "SpeedLimits",
    "TimeLaw",
    "line_duration",
    "rate_caps",
    "time_law",
]
