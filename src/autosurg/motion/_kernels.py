"""Integration kernels: one DMP step of position (d dims) + orientation on a shared phase.

Two interchangeable implementations with the same signature, registered in
:data:`STEP_FUNCTIONS` / :data:`ROLLOUT_FUNCTIONS`:

* ``"numpy"``: plain NumPy, built from the pure functions of :mod:`.bases`,
  :mod:`.obstacles`, :mod:`.rotodilatation` and :mod:`autosurg.world.rotations` (the reference; always available);
* ``"numba"``: the same arithmetic in explicit loops compiled by numba (used by default
  when numba imports; the tests check it against the NumPy path).

Integration (per step of ``dt`` seconds; semi-implicit Euler, exact phase):

* position: ``a = K(g − x) − D v − K(g − x0) s + K M f̂(s) + φ(x, v)``;
  ``v += a dt/τ``; ``x += v dt/τ``;
* orientation: ``e = 2 log(g_o ⊗ q̄)``, ``e0 = 2 log(g_o ⊗ q̄0)``,
  ``a_o = K_o e − D_o η − K_o e0 s + K_o R(q0) f̂_o(s)``; ``η += a_o dt/τ``;
  ``q ← exp(½ η dt/τ) ⊗ q`` (renormalised);
* phase: ``s ← s · exp(−α dt/τ)``.

Arguments shared by both paths (arrays are float64, C-contiguous), packed in the named
structures below so a call site says what it passes: ``step(state, position, orientation,
phase, obstacles, dt, n_steps)`` and ``rollout(..., n_steps, out_x, out_q, stop)``.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from types import ModuleType
from typing import NamedTuple

import numpy as np

from autosurg.world.rotations import quat_conj, quat_exp, quat_log, quat_mul

from . import obstacles as _obs
from .bases import design_matrix

_KIND_NAMES = ("gaussian", "mollifier")


class State(NamedTuple):
    """The integrated state; the kernels update these arrays in place."""

    x: np.ndarray  #: (d,) position
    v: np.ndarray  #: (d,) velocity in normalised time (τ ẋ)
    q: np.ndarray  #: (4,) orientation (w, x, y, z)
    eta: np.ndarray  #: (3,) angular velocity in normalised time (τ ω)
    s: np.ndarray  #: (1,) phase


class PositionTerms(NamedTuple):
    """Position transformation system: start, goal, goal matrix M, weights, gains."""

    x0: np.ndarray  #: (d,)
    g: np.ndarray  #: (d,) (moved in place by a new goal)
    M: np.ndarray  #: (d, d) roto-dilatation of the forcing term (updated in place with g)
    wp: np.ndarray  #: (n_bases, d) forcing-term weights
    K: float
    D: float


class OrientationTerms(NamedTuple):
    """Orientation transformation system; ``with_rot`` False skips it (position-only DMP)."""

    q0: np.ndarray  #: (4,) start quaternion
    gq: np.ndarray  #: (4,) goal quaternion (moved in place by a new goal)
    Rq0: np.ndarray  #: (3, 3) rotation matrix of q0
    wr: np.ndarray  #: (n_bases, 3) forcing-term weights
    Ko: float
    Do: float
    with_rot: bool


class Phase(NamedTuple):
    """Canonical system and bases: ``kind`` 0 Gaussian, 1 mollifier; τ in seconds."""

    centres: np.ndarray  #: (n_bases,)
    widths: np.ndarray  #: (n_bases,)
    kind: int
    alpha: float
    tau: float


class Obstacles(NamedTuple):
    """Packed obstacles (see :func:`.obstacles.pack`); m = 0 for none."""

    centres: np.ndarray  #: (m, d)
    axes: np.ndarray  #: (m, d)
    exponents: np.ndarray  #: (m, d)
    params: np.ndarray  #: (m, 4)


class Stop(NamedTuple):
    """When a rollout may stop early: phase below ``s_end`` and every tolerance met."""

    tol_pos: float  #: m
    tol_rot: float  #: rad
    tol_speed: float  #: m/s
    s_end: float
    stop_early: bool


StepFunction = Callable[[State, PositionTerms, OrientationTerms, Phase, Obstacles, float, int], None]
RolloutFunction = Callable[
    [State, PositionTerms, OrientationTerms, Phase, Obstacles, float, int, np.ndarray, np.ndarray, Stop], int
]
RotodilFunction = Callable[[np.ndarray, np.ndarray, int, np.ndarray], None]


# ------------------------------------------------------------------------ plain NumPy path
def step_numpy(
    st: State, pos: PositionTerms, rot: OrientationTerms, ph: Phase, obs: Obstacles, dt: float, n_steps: int
) -> None:
    """Advance the state ``n_steps`` steps of ``dt`` (NumPy reference implementation)."""
    x, v, q, eta, s = st
    kname = _KIND_NAMES[ph.kind]
    decay = math.exp(-ph.alpha * dt / ph.tau)
    h = dt / ph.tau
    for _ in range(n_steps):
        sv = s[0]
        phi_row = design_matrix(np.array([sv]), ph.centres, ph.widths, kname)[0]
        f = pos.M @ (phi_row @ pos.wp)
        a = pos.K * (pos.g - x) - pos.D * v - pos.K * (pos.g - pos.x0) * sv + pos.K * f
        if obs.centres.shape[0]:
            a = a + _obs.coupling(x[None], v[None], obs.centres, obs.axes, obs.exponents, obs.params)[0]
        v += a * h
        x += v * h
        if rot.with_rot:
            e = quat_log(quat_mul(rot.gq, quat_conj(q)))
            e0 = quat_log(quat_mul(rot.gq, quat_conj(rot.q0)))
            fo = rot.Rq0 @ (phi_row @ rot.wr)
            ao = rot.Ko * e - rot.Do * eta - rot.Ko * e0 * sv + rot.Ko * fo
            eta += ao * h
            qn = quat_mul(quat_exp(eta * h), q)
            q[:] = qn / np.linalg.norm(qn)
        s[0] = sv * decay


def rollout_numpy(
    st: State,
    pos: PositionTerms,
    rot: OrientationTerms,
    ph: Phase,
    obs: Obstacles,
    dt: float,
    n_steps: int,
    out_x: np.ndarray,
    out_q: np.ndarray,
    stop: Stop,
) -> int:
    """Record ``n_steps`` steps into ``out_x (n_steps+1, d)``, ``out_q (n_steps+1, 4)``; return steps taken.

    With ``stop.stop_early``, stops once the phase is below ``s_end`` (t >= τ), ``|g − x| < tol_pos``,
    the speed is below ``tol_speed`` and the orientation error is below ``tol_rot`` (rad).
    """
    out_x[0] = st.x
    out_q[0] = st.q
    for k in range(n_steps):
        step_numpy(st, pos, rot, ph, obs, dt, 1)
        out_x[k + 1] = st.x
        out_q[k + 1] = st.q
        if (
            stop.stop_early
            and st.s[0] <= stop.s_end
            and np.linalg.norm(pos.g - st.x) < stop.tol_pos
            and np.linalg.norm(st.v) / ph.tau < stop.tol_speed
            and (not rot.with_rot or np.linalg.norm(quat_log(quat_mul(rot.gq, quat_conj(st.q)))) < stop.tol_rot)
        ):
            return k + 1
    return n_steps


STEP_FUNCTIONS: dict[str, StepFunction] = {"numpy": step_numpy}
ROLLOUT_FUNCTIONS: dict[str, RolloutFunction] = {"numpy": rollout_numpy}
DEFAULT = "numpy"


# ------------------------------------------------------------------------ numba path
def _import_numba() -> ModuleType | None:
    """numba is a dependency, but the NumPy path must keep working without it."""
    try:
        return importlib.import_module("numba")
    except ImportError:  # pragma: no cover - exercised only on installs without numba
        return None


_nb = _import_numba()

if _nb is not None:
    _jit = _nb.njit(cache=True, nogil=True)

    @_jit
    def _phi_row(sv: float, centres: np.ndarray, widths: np.ndarray, kind: int, out: np.ndarray) -> None:
        n = centres.shape[0]
        total = 0.0
        for i in range(n):
            r = sv - centres[i]
            if kind == 1:
                r2 = (widths[i] * r) ** 2
                out[i] = math.exp(-1.0 / (1.0 - r2)) if r2 < 1.0 else 0.0
            else:
                out[i] = math.exp(-widths[i] * r * r)
            total += out[i]
        if total > 0.0:
            for i in range(n):
                out[i] = sv * out[i] / total
        else:
            # below every support (mollifier tail): the limit of the ratio is the last basis
            for i in range(n):
                out[i] = 0.0
            out[n - 1] = sv

    @_jit
    def _log_err(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
        # out = 2 log(a ⊗ conj(b)), shortest rotation
        w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
        x = -a[0] * b[1] + a[1] * b[0] - a[2] * b[3] + a[3] * b[2]
        y = -a[0] * b[2] + a[1] * b[3] + a[2] * b[0] - a[3] * b[1]
        z = -a[0] * b[3] - a[1] * b[2] + a[2] * b[1] + a[3] * b[0]
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        n = math.sqrt(x * x + y * y + z * z)
        sc = 2.0 * math.atan2(n, w) / n if n > 1e-12 else 2.0
        out[0] = x * sc
        out[1] = y * sc
        out[2] = z * sc

    @_jit
    def _coupling_add(
        x: np.ndarray, v: np.ndarray, oc: np.ndarray, oa: np.ndarray, oe: np.ndarray, op: np.ndarray, acc: np.ndarray
    ) -> None:
        d = x.shape[0]
        m = oc.shape[0]
        u = np.empty(d)
        gr = np.empty(d)
        for j in range(m):
            csum = 0.0
            for i in range(d):
                u[i] = (x[i] - oc[j, i]) / oa[j, i]
                p = 2.0 * oe[j, i]
                csum += u[i] ** p
                gr[i] = p * u[i] ** (p - 1.0) / oa[j, i]
            C = csum - 1.0
            if C < 1e-3:
                C = 1e-3
            strength = op[j, 1]
            eta_ = op[j, 2]
            if op[j, 0] == 0.0:
                mag = strength * math.exp(-eta_ * C) * (eta_ * C + 1.0) / (C * C)
                for i in range(d):
                    acc[i] += mag * gr[i]
                continue
            beta = op[j, 3]
            nv = 0.0
            ng = 0.0
            gv = 0.0
            for i in range(d):
                nv += v[i] * v[i]
                ng += gr[i] * gr[i]
                gv += gr[i] * v[i]
            nv = math.sqrt(nv)
            ng = math.sqrt(ng)
            if nv <= 1e-12 or ng <= 1e-12:
                continue
            cos = gv / (ng * nv)
            if cos >= 0.0:
                continue
            mc = -cos
            pre = strength * nv * C ** (-eta_)
            t1 = beta * mc ** (beta - 1.0)
            t2 = eta_ * mc**beta / C
            for i in range(d):
                p = 2.0 * oe[j, i]
                H = p * (p - 1.0) * u[i] ** (p - 2.0) / (oa[j, i] * oa[j, i])
                dcos = H * (v[i] / nv - cos * gr[i] / ng) / ng
                acc[i] -= pre * (-t1 * dcos - t2 * gr[i])

    @_jit
    def _exp_mul(r: np.ndarray, h: float, q: np.ndarray) -> None:
        # q <- exp(r h / 2) ⊗ q, renormalised (r a rotation-vector rate, h the step)
        rx = 0.5 * r[0] * h
        ry = 0.5 * r[1] * h
        rz = 0.5 * r[2] * h
        half = math.sqrt(rx * rx + ry * ry + rz * rz)
        cw = math.cos(half)
        sc = math.sin(half) / half if half > 1e-12 else 1.0
        ex, ey, ez = rx * sc, ry * sc, rz * sc
        w0, x1, y1, z1 = q[0], q[1], q[2], q[3]
        nw = cw * w0 - ex * x1 - ey * y1 - ez * z1
        nx = cw * x1 + ex * w0 + ey * z1 - ez * y1
        ny = cw * y1 - ex * z1 + ey * w0 + ez * x1
        nz = cw * z1 + ex * y1 - ey * x1 + ez * w0
        nn = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        q[0] = nw / nn
        q[1] = nx / nn
        q[2] = ny / nn
        q[3] = nz / nn

    @_jit
    def step_numba(st: tuple, pos: tuple, rot: tuple, ph: tuple, obs: tuple, dt: float, n_steps: int) -> None:
        """:func:`step_numpy` compiled; the structures arrive as plain tuples (see :func:`_step_numba_entry`)."""
        # unpacked by position, in the field order of State, PositionTerms, ...
        x, v, q, eta, s = st
        x0, g, M, wp, K, D = pos
        q0, gq, Rq0, wr, Ko, Do, with_rot = rot
        centres, widths, kind, alpha, tau = ph
        oc, oa, oe, op = obs
        d = x.shape[0]
        nb = centres.shape[0]
        phi = np.empty(nb)
        fh = np.empty(d)
        acc = np.empty(d)
        e = np.empty(3)
        e0 = np.empty(3)
        fo = np.empty(3)
        decay = math.exp(-alpha * dt / tau)
        h = dt / tau
        for _ in range(n_steps):
            sv = s[0]
            _phi_row(sv, centres, widths, kind, phi)
            for i in range(d):
                acc_f = 0.0
                for b in range(nb):
                    acc_f += phi[b] * wp[b, i]
                fh[i] = acc_f
            for i in range(d):
                mf = 0.0
                for k in range(d):
                    mf += M[i, k] * fh[k]
                acc[i] = K * (g[i] - x[i]) - D * v[i] - K * (g[i] - x0[i]) * sv + K * mf
            if oc.shape[0] > 0:
                _coupling_add(x, v, oc, oa, oe, op, acc)
            for i in range(d):
                v[i] += acc[i] * h
                x[i] += v[i] * h
            if with_rot:
                _log_err(gq, q, e)
                _log_err(gq, q0, e0)
                for i in range(3):
                    acc_f = 0.0
                    for b in range(nb):
                        acc_f += phi[b] * wr[b, i]
                    fo[i] = acc_f
                for i in range(3):
                    rf = Rq0[i, 0] * fo[0] + Rq0[i, 1] * fo[1] + Rq0[i, 2] * fo[2]
                    eta[i] += (Ko * e[i] - Do * eta[i] - Ko * e0[i] * sv + Ko * rf) * h
                _exp_mul(eta, h, q)
            s[0] = sv * decay

    @_jit
    def rollout_numba(
        st: tuple,
        pos: tuple,
        rot: tuple,
        ph: tuple,
        obs: tuple,
        dt: float,
        n_steps: int,
        out_x: np.ndarray,
        out_q: np.ndarray,
        stop: tuple,
    ) -> int:
        """:func:`rollout_numpy` compiled; the structures arrive as plain tuples (fields in their order)."""
        x, v, q, _, s = st
        g = pos[1]
        gq, with_rot = rot[1], rot[6]
        tau = ph[4]
        tol_pos, tol_rot, tol_speed, s_end, stop_early = stop
        d = x.shape[0]
        e = np.empty(3)
        for i in range(d):
            out_x[0, i] = x[i]
        for i in range(4):
            out_q[0, i] = q[i]
        for k in range(n_steps):
            step_numba(st, pos, rot, ph, obs, dt, 1)
            for i in range(d):
                out_x[k + 1, i] = x[i]
            for i in range(4):
                out_q[k + 1, i] = q[i]
            if stop_early and s[0] <= s_end:
                err = 0.0
                sp = 0.0
                for i in range(d):
                    err += (g[i] - x[i]) ** 2
                    sp += v[i] * v[i]
                if math.sqrt(err) < tol_pos and math.sqrt(sp) / tau < tol_speed:
                    if not with_rot:
                        return k + 1
                    _log_err(gq, q, e)
                    if math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2) < tol_rot:
                        return k + 1
        return n_steps

    def _step_numba_entry(
        st: State, pos: PositionTerms, rot: OrientationTerms, ph: Phase, obs: Obstacles, dt: float, n_steps: int
    ) -> None:
        # plain tuples: numba types a NamedTuple argument in Python on every call (~1.5 µs each),
        # a plain tuple in its C fast path; the kernel unpacks the fields in the same order
        step_numba(tuple(st), tuple(pos), tuple(rot), tuple(ph), tuple(obs), dt, n_steps)

    def _rollout_numba_entry(
        st: State,
        pos: PositionTerms,
        rot: OrientationTerms,
        ph: Phase,
        obs: Obstacles,
        dt: float,
        n_steps: int,
        out_x: np.ndarray,
        out_q: np.ndarray,
        stop: Stop,
    ) -> int:
        return int(
            rollout_numba(
                tuple(st), tuple(pos), tuple(rot), tuple(ph), tuple(obs), dt, n_steps, out_x, out_q, tuple(stop)
            )
        )

    STEP_FUNCTIONS["numba"] = _step_numba_entry
    ROLLOUT_FUNCTIONS["numba"] = _rollout_numba_entry
    DEFAULT = "numba"


# ------------------------------------------------------------------------ goal matrix M
def rotodil_numpy(learned: np.ndarray, new: np.ndarray, mode: int, out: np.ndarray) -> None:
    """Write ``M = (|new|/|learned|) R`` into ``out (d, d)``; mode 0 minimal, 1 upright rotation."""
    from .rotodilatation import roto_dilatation

    out[:, :] = roto_dilatation(learned, new, "upright" if mode == 1 else "minimal")


ROTODIL_FUNCTIONS: dict[str, RotodilFunction] = {"numpy": rotodil_numpy}

if _nb is not None:

    @_jit
    def _minimal_into(a: np.ndarray, b: np.ndarray, scale: float, out: np.ndarray) -> None:
        d = a.shape[0]
        na = 0.0
        nb_ = 0.0
        for i in range(d):
            na += a[i] * a[i]
            nb_ += b[i] * b[i]
        na = math.sqrt(na)
        nb_ = math.sqrt(nb_)
        c = 0.0
        for i in range(d):
            c += a[i] * b[i] / (na * nb_)
        if c < -1.0 + 1e-10:
            k = 0
            for i in range(d):
                if abs(a[i]) < abs(a[k]):
                    k = i
            un = np.zeros(d)
            un[k] = 1.0
            dot = a[k] / na
            nn = 0.0
            for i in range(d):
                un[i] -= dot * a[i] / na
                nn += un[i] * un[i]
            nn = math.sqrt(nn)
            for i in range(d):
                for j in range(d):
                    out[i, j] = scale * (
                        (1.0 if i == j else 0.0) - 2.0 * a[i] * a[j] / (na * na) - 2.0 * un[i] * un[j] / (nn * nn)
                    )
            return
        W = np.empty((d, d))
        for i in range(d):
            for j in range(d):
                W[i, j] = (b[i] * a[j] - a[i] * b[j]) / (na * nb_)
        for i in range(d):
            for j in range(d):
                w2 = 0.0
                for k in range(d):
                    w2 += W[i, k] * W[k, j]
                out[i, j] = scale * ((1.0 if i == j else 0.0) + W[i, j] + w2 / (1.0 + c))

    @_jit
    def _upright_frame(a: np.ndarray, F: np.ndarray) -> bool:
        na = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
        e1x, e1y, e1z = a[0] / na, a[1] / na, a[2] / na
        # up = z: e2 = z - (z.e1) e1
        e2x, e2y, e2z = -e1z * e1x, -e1z * e1y, 1.0 - e1z * e1z
        n2 = math.sqrt(e2x * e2x + e2y * e2y + e2z * e2z)
        if n2 < 1e-3:
            return False
        e2x, e2y, e2z = e2x / n2, e2y / n2, e2z / n2
        F[0, 0], F[1, 0], F[2, 0] = e1x, e1y, e1z
        F[0, 1], F[1, 1], F[2, 1] = e2x, e2y, e2z
        F[0, 2] = e1y * e2z - e1z * e2y
        F[1, 2] = e1z * e2x - e1x * e2z
        F[2, 2] = e1x * e2y - e1y * e2x
        return True

    @_jit
    def rotodil_numba(learned: np.ndarray, new: np.ndarray, mode: int, out: np.ndarray) -> None:
        d = new.shape[0]
        nn = 0.0
        nl = 0.0
        for i in range(d):
            nn += new[i] * new[i]
            nl += learned[i] * learned[i]
        nn = math.sqrt(nn)
        nl = math.sqrt(nl)
        if nn < 1e-9:
            for i in range(d):
                for j in range(d):
                    out[i, j] = 0.0
            return
        scale = nn / nl
        if mode == 1 and d == 3:
            Fa = np.empty((3, 3))
            Fb = np.empty((3, 3))
            if _upright_frame(learned, Fa) and _upright_frame(new, Fb):
                for i in range(3):
                    for j in range(3):
                        acc = 0.0
                        for k in range(3):
                            acc += Fb[i, k] * Fa[j, k]
                        out[i, j] = scale * acc
                return
        _minimal_into(learned, new, scale, out)

    ROTODIL_FUNCTIONS["numba"] = rotodil_numba
