"""Forcing-term targets from demonstrations and the one weight fit shared by all of them.

Batch learning (Ginesi, Sansonetto, Fiorini 2019): every demonstration is

1. low-pass filtered (zero phase, default 6 Hz: below physiological tremor), time-normalised
   to [0, 1] (τ = 1) and resampled on one uniform grid of ``n_samples`` points by a cubic
   spline (dVRK logs are jittered; velocities and accelerations are the spline's derivatives);
2. translated to start at 0 and roto-dilated to end at the vector of ones:
   ``x̂(t) = S⁻¹ (x(t) − x0)`` with ``S = (|g − x0| / √d) R``, R the chosen rotation taking
   ``1/√d`` onto the direction of ``g − x0``;
3. turned into its desired forcing term (transformation system solved for f with τ = 1,
   ĝ = 1, x̂0 = 0): ``f̃ = (ẍ̂ + D ẋ̂)/K − (1 − x̂) + s``.

Because every demonstration lives on the same phase grid, the stacked least-squares problem
``min Σⱼ ‖Φ w − f̃ⱼ‖²`` has the same solution as ``min ‖Φ w − mean(f̃ⱼ)‖²`` (equal normal
equations), which is what :func:`fit_weights` solves.

Orientation (Ude et al. 2014 form, see :mod:`autosurg.motion.dmp`): the target is
``f̃_o = (ω̇ + D_o ω)/K_o − 2 log(g_o ⊗ q̄) + 2 log(g_o ⊗ q̄0) s`` in the world frame,
``ω = 2 vec(q̇ ⊗ q̄)``, ``ω̇ = 2 vec(q̈ ⊗ q̄)``, then expressed in the start frame
(``R(q0)ᵀ f̃_o``) so that it is invariant to a rotation of the whole demonstration.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, filtfilt

from autosurg.world import InputError
from autosurg.world.rotations import (
    check_quaternions,
    make_continuous,
    quat_conj,
    quat_log,
    quat_mul,
    quaternion_to_matrix,
)

from .bases import design_matrix, phase
from .rotodilatation import ZERO_LENGTH, roto_dilatation

#: A demonstration must move at least this far (m) between start and goal to be roto-dilated.
MIN_DISPLACEMENT = 1e-6


@dataclass(frozen=True)
class Resampled:
    """One demonstration on the normalised grid ``u = 0..1`` (``n_samples`` points)."""

    duration: float
    x: np.ndarray  # (n, d)
    xd: np.ndarray  # (n, d), d/du
    xdd: np.ndarray  # (n, d)
    q: np.ndarray | None  # (n, 4)
    omega: np.ndarray | None  # (n, 3), world frame, per unit u
    omega_d: np.ndarray | None  # (n, 3)


def clean_samples(
    t: np.ndarray, y: np.ndarray, what: str, q: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Validate a recorded trajectory and drop repeated timestamps.

    Parameters
    ----------
    t : (n,) seconds; y : (n, d); q : (n, 4) or None

    Raises
    ------
    InputError
        mismatched shapes, NaN/inf, fewer than 4 distinct samples, zero duration,
        non-unit quaternions; the message names ``what``.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != t.shape[0]:
        raise InputError(
            f"{what}: expected positions of shape ({t.shape[0]}, d) to match {t.shape[0]} timestamps, got {y.shape}."
        )
    if q is not None:
        q = np.asarray(q, dtype=float)
        if q.shape != (t.shape[0], 4):
            raise InputError(f"{what}: expected quaternions of shape ({t.shape[0]}, 4), got {q.shape}.")
        q = check_quaternions(q, what)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError(f"{what}: timestamps or positions contain NaN or infinite values.")
    order = np.argsort(t, kind="stable")
    t, y = t[order], y[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, y = t[keep], y[keep]
    if q is not None:
        q = make_continuous(q[order][keep])
    if t.shape[0] < 4:
        raise InputError(f"{what}: needs at least 4 samples with distinct timestamps, got {t.shape[0]}.")
    if t[-1] - t[0] <= 0:
        raise InputError(f"{what}: has zero duration.")
    return t, y, q


@functools.lru_cache(maxsize=64)
def _butter_lowpass(wn: float) -> tuple[np.ndarray, np.ndarray]:
    """``butter(4, wn)``, kept: a demonstration's positions and quaternions share their rate,
    and SciPy's design costs more than the filtering (read-only arrays, shared by callers)."""
    b, a = butter(4, wn)
    b.flags.writeable = False
    a.flags.writeable = False
    return b, a


def lowpass(t: np.ndarray, y: np.ndarray, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-phase 4th-order Butterworth low-pass of a (jittered) log, returned on a uniform grid.

    The log is first interpolated linearly onto a uniform grid at its mean rate; the filter
    pads by point reflection, which keeps the first and last samples (start and goal).
    """
    n = t.shape[0]
    rate = (n - 1) / (t[-1] - t[0])
    if cutoff_hz >= 0.45 * rate or n < 16:
        return t, y
    tu = np.linspace(t[0], t[-1], n)
    if y.shape[1] == 0:
        return tu, np.zeros((n, 0))
    yu = np.stack([np.interp(tu, t, y[:, k]) for k in range(y.shape[1])], axis=1)
    b, a = _butter_lowpass(float(cutoff_hz / (0.5 * rate)))
    return tu, filtfilt(b, a, yu, axis=0, padtype="odd", padlen=min(n - 1, 3 * max(len(a), len(b)) * 4))


def resample(
    t: np.ndarray, y: np.ndarray, q: np.ndarray | None, n_samples: int, lowpass_hz: float | None = None
) -> Resampled:
    """Spline a cleaned trajectory onto the normalised grid (see the module docstring).

    With ``lowpass_hz``, positions and quaternions are low-pass filtered first (physiological
    tremor at 8-12 Hz is noise to the primitive, and differentiating it twice would dominate
    the forcing term of slow demonstrations).
    """
    if lowpass_hz is not None:
        t_f, y = lowpass(t, y, lowpass_hz)
        if q is not None:
            _, q = lowpass(t, q, lowpass_hz)
            q = q / np.linalg.norm(q, axis=1, keepdims=True)
        t = t_f
    duration = float(t[-1] - t[0])
    u = (t - t[0]) / duration
    grid = np.linspace(0.0, 1.0, n_samples)
    if y.shape[1]:
        sp = CubicSpline(u, y, axis=0, bc_type="natural")
        x, xd, xdd = sp(grid), sp(grid, 1), sp(grid, 2)
    else:  # orientation-only primitive
        x = xd = xdd = np.zeros((n_samples, 0))
    if q is None:
        return Resampled(duration, x, xd, xdd, None, None, None)
    sq = CubicSpline(u, q, axis=0, bc_type="natural")
    qr = sq(grid)
    qr /= np.linalg.norm(qr, axis=1, keepdims=True)
    qd, qdd = sq(grid, 1), sq(grid, 2)
    # tangent projection: the spline of unit quaternions is only approximately unit
    qd = qd - np.sum(qd * qr, axis=1, keepdims=True) * qr
    cq = quat_conj(qr)
    omega = 2.0 * quat_mul(qd, cq)[:, 1:]
    omega_d = 2.0 * quat_mul(qdd, cq)[:, 1:]
    return Resampled(duration, x, xd, xdd, qr, omega, omega_d)


def position_targets(r: Resampled, K: float, D: float, alpha: float, rotation: str, what: str) -> np.ndarray:
    """Desired forcing term of one resampled demonstration in the normalised frame, shape (n, d)."""
    x0, g = r.x[0], r.x[-1]
    disp = g - x0
    if np.linalg.norm(disp) < MIN_DISPLACEMENT:
        raise InputError(
            f"{what}: starts and ends at the same position (|g - x0| = {np.linalg.norm(disp):.2e} m), "
            "so it cannot be roto-dilated; learn it as part of a longer gesture."
        )
    d = disp.shape[0]
    S = roto_dilatation(np.ones(d), disp, rotation)
    Sinv = np.linalg.inv(S)
    xh = (r.x - x0) @ Sinv.T
    vh = r.xd @ Sinv.T
    ah = r.xdd @ Sinv.T
    s = phase(np.linspace(0.0, 1.0, r.x.shape[0]), alpha)[:, None]
    return (ah + D * vh) / K - (1.0 - xh) + s


def orientation_targets(r: Resampled, Ko: float, Do: float, alpha: float) -> np.ndarray:
    """Desired orientation forcing term in the start frame, shape (n, 3)."""
    q, omega, omega_d = r.q, r.omega, r.omega_d
    if q is None or omega is None or omega_d is None:
        raise InputError("orientation_targets: the demonstration has no orientation (quaternions) to learn from.")
    g = q[-1]
    e = quat_log(quat_mul(g[None], quat_conj(q)))
    s = phase(np.linspace(0.0, 1.0, q.shape[0]), alpha)[:, None]
    f_world = (omega_d + Do * omega) / Ko - e + e[0] * s
    return f_world @ quaternion_to_matrix(q[0])  # row-wise R(q0)ᵀ f


def fit_weights(
    targets: np.ndarray, centres: np.ndarray, widths: np.ndarray, kind: str, alpha: float, ridge: float = 1e-10
) -> np.ndarray:
    """Least-squares weights ``(n_bases, d)`` of the mean target ``(n, d)`` on the shared phase grid.

    A tiny ridge term keeps the normal equations regular where few samples touch a
    compactly supported basis.
    """
    n = targets.shape[0]
    Phi = design_matrix(phase(np.linspace(0.0, 1.0, n), alpha), centres, widths, kind)
    A = Phi.T @ Phi
    A[np.diag_indices_from(A)] += ridge * max(1.0, float(np.trace(A)) / A.shape[0])
    return np.linalg.solve(A, Phi.T @ targets)


def zero_length(v: np.ndarray) -> bool:
    return float(np.linalg.norm(v)) < ZERO_LENGTH
