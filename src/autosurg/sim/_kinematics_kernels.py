"""Compiled forward kinematics and damped-least-squares IK of the PSM (:mod:`.kinematics`).

The NumPy functions of :mod:`.kinematics` are the reference; this module holds the same
arithmetic as explicit loops compiled by numba (``cache=True``), registered in
:data:`FK_FUNCTIONS` and :data:`SOLVE_FUNCTIONS` under ``"numba"`` when numba imports, and the
default then. An episode solves the IK of both arms every 5 ms control cycle (about 6000
solves in a one-ring episode with its calibration); the NumPy solve costs about 0.5 ms, the
compiled one about 10 us. The tests check both paths against each other and against the
MuJoCo model.

Signatures (all arrays float64, C-contiguous):

* ``fk(q, A, theta_off, d_off, revolute, T_tip, out)``: frames 1..6 and the tip, ``out``
  (7, 4, 4), of joints ``q`` (6,) (``A`` (6, 4, 4) the fixed parts of the link transforms,
  ``revolute`` (6,) 1.0 for a revolute joint, 0.0 for the prismatic one);
* ``solve(T_target, q0, lo, hi, W, lam, max_iter, pos_tol, rot_tol, A, theta_off, d_off,
  revolute, T_tip) -> (q, dp, dr)``: :func:`autosurg.sim.kinematics._solve_from_numpy`.
"""

from __future__ import annotations

from typing import Any

HAVE_NUMBA = True
try:  # numba is a dependency, but the NumPy path must keep working without it
    import numba as _nb
except ImportError:  # pragma: no cover - exercised only on installs without numba
    HAVE_NUMBA = False

FK_FUNCTIONS: dict[str, Any] = {}
SOLVE_FUNCTIONS: dict[str, Any] = {}

if HAVE_NUMBA:
    import numpy as np

    _jit = _nb.njit(cache=True, nogil=True)

    @_jit
    def fk_numba(
        q: np.ndarray,
        A: np.ndarray,
        theta_off: np.ndarray,
        d_off: np.ndarray,
        revolute: np.ndarray,
        T_tip: np.ndarray,
        out: np.ndarray,
    ) -> None:
        L = np.empty((4, 4))
        T = np.empty((4, 4))
        for i in range(6):
            th = theta_off[i] + q[i] * revolute[i]
            d = d_off[i] + q[i] * (1.0 - revolute[i])
            c, s = np.cos(th), np.sin(th)
            for r in range(4):
                L[r, 0] = A[i, r, 0] * c + A[i, r, 1] * s
                L[r, 1] = -A[i, r, 0] * s + A[i, r, 1] * c
                L[r, 2] = A[i, r, 2]
                L[r, 3] = A[i, r, 2] * d + A[i, r, 3]
            if i == 0:
                for r in range(4):
                    for k in range(4):
                        T[r, k] = L[r, k]
            else:
                for r in range(4):
                    for k in range(4):
                        T[r, k] = (
                            out[i - 1, r, 0] * L[0, k]
                            + out[i - 1, r, 1] * L[1, k]
                            + out[i - 1, r, 2] * L[2, k]
                            + out[i - 1, r, 3] * L[3, k]
                        )
            for r in range(4):
                for k in range(4):
                    out[i, r, k] = T[r, k]
        for r in range(4):
            for k in range(4):
                out[6, r, k] = (
                    out[5, r, 0] * T_tip[0, k]
                    + out[5, r, 1] * T_tip[1, k]
                    + out[5, r, 2] * T_tip[2, k]
                    + out[5, r, 3] * T_tip[3, k]
                )

    @_jit
    def _rotation_log_into(R: np.ndarray, out: np.ndarray, o: int) -> None:
        """:func:`autosurg.sim.kinematics.rotation_log` of ``R`` (3, 3) into ``out[o:o+3]``."""
        c = (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0
        c = min(1.0, max(-1.0, c))
        angle = np.arccos(c)
        w0, w1, w2 = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
        if angle < 1e-9:
            out[o], out[o + 1], out[o + 2] = 0.5 * w0, 0.5 * w1, 0.5 * w2
        elif np.pi - angle < 1e-6:
            k = 0
            if R[1, 1] > R[k, k]:
                k = 1
            if R[2, 2] > R[k, k]:
                k = 2
            den = np.sqrt(2.0 * (1.0 + R[k, k]))
            for j in range(3):
                out[o + j] = (R[j, k] + (1.0 if j == k else 0.0)) / den * angle
        else:
            f = angle / (2.0 * np.sin(angle))
            out[o], out[o + 1], out[o + 2] = w0 * f, w1 * f, w2 * f

    @_jit
    def solve_numba(
        T_target: np.ndarray,
        q0: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        W: np.ndarray,
        lam: float,
        max_iter: int,
        pos_tol: float,
        rot_tol: float,
        A: np.ndarray,
        theta_off: np.ndarray,
        d_off: np.ndarray,
        revolute: np.ndarray,
        T_tip: np.ndarray,
    ) -> tuple[np.ndarray, float, float]:
        q = np.empty(6)
        for i in range(6):
            q[i] = min(hi[i], max(lo[i], q0[i]))
        F = np.empty((7, 4, 4))
        Rerr = np.empty((3, 3))
        e = np.empty(6)
        J = np.empty((6, 6))
        M = np.empty((6, 6))
        b = np.empty(6)
        dp = np.inf
        dr = np.inf
        for _ in range(max_iter):
            fk_numba(q, A, theta_off, d_off, revolute, T_tip, F)
            for j in range(3):
                e[j] = T_target[j, 3] - F[6, j, 3]
            # R_target R^T
            for r in range(3):
                for k in range(3):
                    Rerr[r, k] = T_target[r, 0] * F[6, k, 0] + T_target[r, 1] * F[6, k, 1] + T_target[r, 2] * F[6, k, 2]
            _rotation_log_into(Rerr, e, 3)
            dp = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            dr = np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
            if dp < pos_tol and dr < rot_tol:
                break
            # weighted geometric Jacobian (rows v, omega) of the tip
            for i in range(6):
                zx, zy, zz = F[i, 0, 2], F[i, 1, 2], F[i, 2, 2]
                if revolute[i] > 0.5:
                    rx = F[6, 0, 3] - F[i, 0, 3]
                    ry = F[6, 1, 3] - F[i, 1, 3]
                    rz = F[6, 2, 3] - F[i, 2, 3]
                    J[0, i] = (zy * rz - zz * ry) * W[0]
                    J[1, i] = (zz * rx - zx * rz) * W[1]
                    J[2, i] = (zx * ry - zy * rx) * W[2]
                    J[3, i] = zx * W[3]
                    J[4, i] = zy * W[4]
                    J[5, i] = zz * W[5]
                else:
                    J[0, i] = zx * W[0]
                    J[1, i] = zy * W[1]
                    J[2, i] = zz * W[2]
                    J[3, i] = 0.0
                    J[4, i] = 0.0
                    J[5, i] = 0.0
            # normal equations (J^T J + lam I) dq = J^T W e, solved by Cholesky (SPD)
            for r in range(6):
                s = 0.0
                for k in range(6):
                    s += J[k, r] * e[k] * W[k]
                b[r] = s
                for c in range(r + 1):
                    s = 0.0
                    for k in range(6):
                        s += J[k, r] * J[k, c]
                    M[r, c] = s
            for r in range(6):
                M[r, r] += lam
            for r in range(6):
                for c in range(r + 1):
                    s = M[r, c]
                    for k in range(c):
                        s -= M[r, k] * M[c, k]
                    if r == c:
                        M[r, r] = np.sqrt(s)
                    else:
                        M[r, c] = s / M[c, c]
            for r in range(6):  # forward substitution L y = b
                s = b[r]
                for k in range(r):
                    s -= M[r, k] * b[k]
                b[r] = s / M[r, r]
            for r in range(5, -1, -1):  # back substitution L^T dq = y
                s = b[r]
                for k in range(r + 1, 6):
                    s -= M[k, r] * b[k]
                b[r] = s / M[r, r]
            for i in range(6):
                q[i] = min(hi[i], max(lo[i], q[i] + b[i]))
        return q, dp, dr

    FK_FUNCTIONS["numba"] = fk_numba
    SOLVE_FUNCTIONS["numba"] = solve_numba


__all__ = ["FK_FUNCTIONS", "HAVE_NUMBA", "SOLVE_FUNCTIONS"]
