"""Dynamic Movement Primitives: position (d dims), orientation (unit quaternions), Cartesian pose.

Notation (DESIGN.md; Ginesi et al. IROS 2020, eq. 1; Ude et al. ICRA 2014; Saveriano et al. 2019):

* canonical system ``τ ṡ = −α s``, ``s(0) = 1`` (shared by position and orientation, so both
  finish together);
* position ``τ v̇ = K(g − x) − D v − K(g − x0) s + K M f̂(s) + φ(x, v)``, ``τ ẋ = v``,
  ``D = 2√K``; ``f̂`` is learned in the normalised frame (start 0, goal 1) and ``M`` maps it onto
  the current ``g − x0`` (roto-dilatation invariance, :func:`.rotodilatation.roto_dilatation`);
  ``φ`` is the obstacle coupling (:mod:`.obstacles`);
* orientation ``τ η̇ = K_o 2 log(g_o ⊗ q̄) − D_o η − K_o 2 log(g_o ⊗ q̄0) s + K_o R(q0) f̂_o(s)``,
  ``τ q̇ = ½ η ⊗ q`` (η = τ ω, ω the angular velocity in the world frame).

Every primitive has the same verbs: ``learn`` (one or many demonstrations), ``open_loop``
(a whole rollout), ``reset`` (start a motion) and ``step`` (advance it online, with a goal that may
move, obstacles that may move and an optional measured state). A motion ends when it has
converged (``|g − x| < tol_position``, orientation error < ``tol_rotation``, speed
< ``tol_speed`` and ``u >= 1``) or when its time budget (default 3 τ) runs out.

Time scaling: the state ``(x, v, q, η, s)`` evolves in the normalised time ``u`` (``du = dt / τ``),
so the path does not depend on τ (the static and the dynamic obstacle potentials take ``v``,
the scaled velocity, so they are τ-invariant too). τ may change while a motion runs
(:meth:`_Primitive.set_tau`): that warps time along the same path, which is how a motion is
run as fast as an arm can track (:mod:`.timing`). :meth:`_Primitive.predict` rolls the path
out from the current state in normalised time without disturbing the motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, TypeAlias

import numpy as np

from autosurg.world import InputError, Pose
from autosurg.world.rotations import check_quaternions, quat_conj, quat_log, quat_mul, quaternion_to_matrix

from . import _kernels
from .bases import BASIS_CODES, basis_parameters
from .demonstrations import Demonstration
from .learning import clean_samples, fit_weights, orientation_targets, position_targets, resample
from .obstacles import Superquadric, pack
from .rotodilatation import ROTATIONS

#: Obstacles a primitive accepts: packed once (:class:`ObstacleSet`), a list of volumes, or none.
Obstacles: TypeAlias = "ObstacleSet | Sequence[Superquadric] | None"
#: One learning sample: times (n,), positions (n, d), quaternions (n, 4) or None.
Sample: TypeAlias = tuple[np.ndarray, np.ndarray, np.ndarray | None]


@dataclass(frozen=True)
class DMPConfig:
    """Hyper-parameters (authors' defaults: N = 50 i.e. 51 bases, K ≈ 1050, α = 4).

    Attributes
    ----------
    n_bases : N + 1 basis functions
    K : position stiffness (1/s²); D = 2√K
    alpha : canonical-system decay
    basis : "mollifier" or "gaussian"
    rotation : "minimal" (the paper's) or "upright" (keeps world z up; 3-D only)
    K_o : orientation stiffness, defaults to K
    n_samples : points of the normalised learning grid (dt = 1/(n_samples − 1) at τ = 1)
    lowpass_hz : cut-off of the zero-phase low-pass applied to demonstrations (None: off)
    """

    n_bases: int = 51
    K: float = 1050.0
    alpha: float = 4.0
    basis: str = "mollifier"
    rotation: str = "minimal"
    K_o: float | None = None
    n_samples: int = 201
    lowpass_hz: float | None = 6.0

    def __post_init__(self) -> None:
        if self.basis not in BASIS_CODES:
            raise InputError(f"basis: expected one of {', '.join(BASIS_CODES)}, got {self.basis!r}.")
        if self.rotation not in ROTATIONS:
            raise InputError(f"rotation: expected one of {', '.join(ROTATIONS)}, got {self.rotation!r}.")
        for name in ("K", "alpha"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name}: expected a positive number, got {v!r}.")
        if self.K_o is not None and not (math.isfinite(self.K_o) and self.K_o > 0):
            raise InputError(f"K_o: expected a positive number, got {self.K_o!r}.")
        if not (isinstance(self.n_samples, int) and self.n_samples >= 10):
            raise InputError(f"n_samples: expected an integer >= 10, got {self.n_samples!r}.")
        if self.lowpass_hz is not None and not (math.isfinite(self.lowpass_hz) and self.lowpass_hz > 0):
            raise InputError(f"lowpass_hz: expected a positive cut-off in Hz or None, got {self.lowpass_hz!r}.")
        basis_parameters(self.n_bases, self.alpha, self.basis)

    @property
    def Ko(self) -> float:
        return float(self.K if self.K_o is None else self.K_o)


class StepResult(NamedTuple):
    """State after one online step (copies; position (d,), quaternion (4,) or None)."""

    position: np.ndarray
    quaternion: np.ndarray | None
    velocity: np.ndarray
    phase: float
    t: float
    status: str  # "running", "converged" or "budget"

    @property
    def done(self) -> bool:
        return self.status != "running"


@dataclass(frozen=True)
class Trajectory:
    """An open-loop rollout: times (n,) s, positions (n, d), quaternions (n, 4) or None."""

    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray | None
    status: str
    backend: str = field(default="numpy")

    def __len__(self) -> int:
        return int(self.t.shape[0])


class ObstacleSet:
    """Obstacles packed once for the kernels; move them in place for dynamic scenes.

    Parameters
    ----------
    obstacles : sequence of :class:`Superquadric` (all of one dimension d)
    """

    def __init__(self, obstacles: Sequence[Superquadric] = (), d: int = 3) -> None:
        self.obstacles = list(obstacles)
        self.centres, self.axes, self.exponents, self.params = (
            np.ascontiguousarray(a) for a in pack(self.obstacles, d)
        )
        self.d = d
        # the kernels' view of the same arrays (move() writes into centres in place)
        self.packed = _kernels.Obstacles(self.centres, self.axes, self.exponents, self.params)

    def __len__(self) -> int:
        return self.centres.shape[0]

    def move(self, index: int, centre: np.ndarray) -> None:
        """Set the centre (d,) of obstacle ``index`` (e.g. a peg seen elsewhere, a moving tool)."""
        c = np.asarray(centre, dtype=float).reshape(-1)
        if c.shape != (self.d,) or not np.all(np.isfinite(c)):
            raise InputError(f"ObstacleSet.move: expected a finite centre of shape ({self.d},), got {centre!r}.")
        self.centres[index] = c


def _as_obstacle_set(obstacles: Obstacles, d: int) -> ObstacleSet:
    if obstacles is None:
        return ObstacleSet((), d)
    if isinstance(obstacles, ObstacleSet):
        if obstacles.d != d:
            raise InputError(f"obstacles: expected {d}-dimensional obstacles, got {obstacles.d}.")
        return obstacles
    return ObstacleSet(obstacles, d)


def _vector(value: np.ndarray, d: int, what: str) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (d,):
        raise InputError(f"{what}: expected shape ({d},), got {np.shape(value)}.")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{what}: contains NaN or infinite values.")
    return np.array(v, dtype=float)  # own, writeable copy (Pose arrays are read-only)


class _Primitive:
    """State and numerics shared by the three public primitives (d position dims, optional orientation)."""

    def __init__(self, d: int, with_rot: bool, config: DMPConfig | None, backend: str | None) -> None:
        self.config = config or DMPConfig()
        self.d = d
        self.with_rot = with_rot
        if backend is None:
            backend = _kernels.DEFAULT
        if backend not in _kernels.STEP_FUNCTIONS:
            raise InputError(f"backend: expected one of {', '.join(_kernels.STEP_FUNCTIONS)}, got {backend!r}.")
        self.backend = backend
        c = self.config
        self.centres, self.widths = basis_parameters(c.n_bases, c.alpha, c.basis)
        self.kind = BASIS_CODES[c.basis]
        self.D = 2.0 * math.sqrt(c.K)
        self.Do = 2.0 * math.sqrt(c.Ko)
        self.wp = np.zeros((c.n_bases, d))
        self.wr = np.zeros((c.n_bases, 3))
        self.duration = 1.0
        self.n_demos = 0
        self._ones = np.ones(d)
        self._rotmode = 1 if c.rotation == "upright" else 0
        self._started = False

    # ------------------------------------------------------------------ learning
    @property
    def learned(self) -> bool:
        return self.n_demos > 0

    def _learn(self, samples: Sequence[Sample], names: list[str]) -> None:
        if not samples:
            raise InputError("learn: expected at least one demonstration, got none.")
        c = self.config
        pos_sum = np.zeros((c.n_samples, self.d))
        rot_sum = np.zeros((c.n_samples, 3))
        durations = []
        for (t, y, q), name in zip(samples, names, strict=True):
            t, y, q = clean_samples(t, y, name, q)
            if y.shape[1] != self.d:
                raise InputError(f"{name}: expected {self.d}-dimensional positions, got {y.shape[1]}.")
            r = resample(t, y, q, c.n_samples, c.lowpass_hz)
            durations.append(r.duration)
            if self.d:
                pos_sum += position_targets(r, c.K, self.D, c.alpha, c.rotation, name)
            if self.with_rot:
                rot_sum += orientation_targets(r, c.Ko, self.Do, c.alpha)
        n = len(samples)
        if self.d:
            self.wp = np.ascontiguousarray(fit_weights(pos_sum / n, self.centres, self.widths, c.basis, c.alpha))
        if self.with_rot:
            self.wr = np.ascontiguousarray(fit_weights(rot_sum / n, self.centres, self.widths, c.basis, c.alpha))
        self.duration = float(np.mean(durations))
        self.n_demos = n

    # ------------------------------------------------------------------ execution
    def _reset(
        self,
        x0: np.ndarray,
        g: np.ndarray,
        q0: np.ndarray | None,
        gq: np.ndarray | None,
        tau: float | None,
        obstacles: Obstacles,
        velocity: np.ndarray | None,
        time_budget: float | None,
    ) -> None:
        if not self.learned:
            raise InputError("reset: the primitive has not learned any demonstration yet.")
        tau = self.duration if tau is None else float(tau)
        if not (math.isfinite(tau) and tau > 0):
            raise InputError(f"tau: expected a positive duration in seconds, got {tau!r}.")
        self.tau = tau
        self.x0 = _vector(x0, self.d, "start position")
        self.x = self.x0.copy()
        self.v = np.zeros(self.d) if velocity is None else _vector(velocity, self.d, "start velocity") * tau
        self.g = _vector(g, self.d, "goal position")
        self.M = np.zeros((self.d, self.d))
        if self.with_rot:
            self.q0 = np.ascontiguousarray(check_quaternions(np.asarray(q0, float).reshape(-1), "start quaternion"))
            self.q = self.q0.copy()
            self.gq = np.ascontiguousarray(check_quaternions(np.asarray(gq, float).reshape(-1), "goal quaternion"))
            self.Rq0 = np.ascontiguousarray(quaternion_to_matrix(self.q0))
        else:
            self.q0 = np.array([1.0, 0, 0, 0])
            self.q = self.q0.copy()
            self.gq = self.q0.copy()
            self.Rq0 = np.eye(3)
        self.eta = np.zeros(3)
        self.s = np.ones(1)
        self.t = 0.0
        self.u = 0.0  # normalised time: integral of dt / tau
        self.obstacles = _as_obstacle_set(obstacles, self.d)
        self.time_budget = 3.0 * tau if time_budget is None else float(time_budget)
        if not (math.isfinite(self.time_budget) and self.time_budget > 0):
            raise InputError(f"time_budget: expected a positive number of seconds, got {time_budget!r}.")
        self.status = "running"
        self.tol_position = 5e-4
        self.tol_rotation = math.radians(0.5)
        self.tol_speed = 5e-3
        if self.d:
            _kernels.ROTODIL_FUNCTIONS[self.backend](self._ones, self.g - self.x0, self._rotmode, self.M)
        self._step_fn = _kernels.STEP_FUNCTIONS[self.backend]
        # the kernels' arguments; their arrays are updated in place, so the tuples stay valid
        self._state = _kernels.State(self.x, self.v, self.q, self.eta, self.s)
        self._position = _kernels.PositionTerms(self.x0, self.g, self.M, self.wp, self.config.K, self.D)
        self._orientation = _kernels.OrientationTerms(
            self.q0, self.gq, self.Rq0, self.wr, self.config.Ko, self.Do, self.with_rot
        )
        self._phase = _kernels.Phase(self.centres, self.widths, self.kind, self.config.alpha, self.tau)
        self._started = True

    def set_tau(self, tau: float) -> None:
        """Change the temporal scaling τ (s) of the running motion from the next step on.

        The normalised state is kept, so the motion continues along the same path at the
        speed ``dx/du / τ``: a time warp, not a new motion.
        """
        if not self._started:
            raise InputError("set_tau: call reset(...) before changing the time scaling of a motion.")
        tau = float(tau)
        if not (math.isfinite(tau) and tau > 0):
            raise InputError(f"tau: expected a positive duration in seconds, got {tau!r}.")
        if tau != self.tau:
            self.tau = tau
            self._phase = self._phase._replace(tau=tau)

    def predict(self, du: float = 0.002, max_u: float = 3.0) -> Trajectory:
        """The rest of the path from the current state, in normalised time, until it converges
        (``u >= 1`` and the tolerances) or ``max_u``; the motion itself is not advanced.

        Returns
        -------
        Trajectory whose ``t`` is the normalised time ``u`` (starting at the current ``u``),
        positions (n, d) and quaternions (n, 4) (None without orientation).
        """
        if not self._started:
            raise InputError("predict: call reset(...) before predicting a motion.")
        if not (du > 0 and math.isfinite(du) and max_u > 0):
            raise InputError(f"predict: expected du > 0 and max_u > 0, got {du!r} and {max_u!r}.")
        state = _kernels.State(*(a.copy() for a in self._state))
        n = max(1, int(math.ceil(max(max_u - self.u, du) / du)))
        out_x = np.empty((n + 1, self.d))
        out_q = np.empty((n + 1, 4))
        # in normalised time (tau = 1); the positional state is a copy, so the motion stays put
        taken = _kernels.ROLLOUT_FUNCTIONS[self.backend](
            state,
            self._position,
            self._orientation,
            self._phase._replace(tau=1.0),
            self.obstacles.packed,
            du,
            n,
            out_x,
            out_q,
            self._stop(stop_early=True),
        )
        u = self.u + np.arange(taken + 1) * du
        return Trajectory(
            u, out_x[: taken + 1], out_q[: taken + 1] if self.with_rot else None, "predicted", self.backend
        )

    def _stop(self, stop_early: bool) -> _kernels.Stop:
        # the rollout's phase test: s below exp(-alpha) is u >= 1 counted from the motion's start
        s_end = math.exp(-self.config.alpha) * (1 + 1e-9)
        return _kernels.Stop(self.tol_position, self.tol_rotation, self.tol_speed, s_end, stop_early)

    def _use_obstacles(self, obstacles: Obstacles) -> None:
        if obstacles is not self.obstacles:
            self.obstacles = _as_obstacle_set(obstacles, self.d)

    def _set_goal(self, g: np.ndarray | None, gq: np.ndarray | None) -> None:
        if g is not None:
            g = np.asarray(g, dtype=float)
            if g.shape != (self.d,) or not math.isfinite(float(g.sum())):
                raise InputError(f"goal position: expected a finite array of shape ({self.d},), got {g!r}.")
            self.g[:] = g
            _kernels.ROTODIL_FUNCTIONS[self.backend](self._ones, self.g - self.x0, self._rotmode, self.M)
        if gq is not None and self.with_rot:
            gq = np.asarray(gq, dtype=float)
            n = float(np.sqrt(gq @ gq)) if gq.shape == (4,) else float("nan")
            if not (abs(n - 1.0) < 1e-2):
                raise InputError(f"goal quaternion: expected a unit (w, x, y, z) quaternion, got {gq!r}.")
            self.gq[:] = gq / n

    def _measure(self, x: np.ndarray | None, q: np.ndarray | None) -> None:
        if x is not None:
            x = np.asarray(x, dtype=float)
            if x.shape != (self.d,) or not math.isfinite(float(x.sum())):
                raise InputError(f"measured position: expected a finite array of shape ({self.d},), got {x!r}.")
            self.x[:] = x
        if q is not None and self.with_rot:
            q = np.asarray(q, dtype=float)
            n = float(np.sqrt(q @ q)) if q.shape == (4,) else float("nan")
            if not (abs(n - 1.0) < 1e-2):
                raise InputError(f"measured quaternion: expected a unit (w, x, y, z) quaternion, got {q!r}.")
            self.q[:] = (q if q @ self.q >= 0 else -q) / n

    def _advance(self, dt: float, n_substeps: int) -> StepResult:
        if not self._started:
            raise InputError("step: call reset(...) before stepping a primitive.")
        if not (dt > 0 and math.isfinite(dt)):
            raise InputError(f"dt: expected a positive step in seconds, got {dt!r}.")
        if self.status == "running":
            self._step_fn(
                self._state,
                self._position,
                self._orientation,
                self._phase,
                self.obstacles.packed,
                dt / n_substeps,
                n_substeps,
            )
            self.t += dt
            self.u += dt / self.tau
            self.status = self._check_status()
        return StepResult(
            self.x.copy(),
            self.q.copy() if self.with_rot else None,
            self.v / self.tau,
            float(self.s[0]),
            self.t,
            self.status,
        )

    def _check_status(self) -> str:
        if not math.isfinite(float(self.x.sum()) + float(self.q.sum())):
            # cannot happen with finite inputs (clamped potentials); never hand NaN onwards
            raise InputError("step: the integration diverged; reduce dt or the obstacle strength.")
        if self.u >= 1.0 - 1e-12 and self._at_rest_on_goal():
            return "converged"
        if self.t >= self.time_budget - 1e-12:
            return "budget"
        return "running"

    def _at_rest_on_goal(self) -> bool:
        dx = self.g - self.x
        return (
            math.sqrt(float(dx @ dx)) < self.tol_position
            and math.sqrt(float(self.v @ self.v)) / self.tau < self.tol_speed
            and (not self.with_rot or self.rotation_error() < self.tol_rotation)
        )

    def rotation_error(self) -> float:
        """Angle (rad) between the current and the goal orientation."""
        return float(np.linalg.norm(quat_log(quat_mul(self.gq, quat_conj(self.q)))))

    def _open_loop(self, dt: float, duration: float | None, max_steps: int | None) -> Trajectory:
        if not (dt > 0 and math.isfinite(dt)):
            raise InputError(f"dt: expected a positive step in seconds, got {dt!r}.")
        if duration is not None:
            if not (duration > 0 and math.isfinite(duration)):
                raise InputError(f"duration: expected a positive number of seconds, got {duration!r}.")
            n = int(round(duration / dt))
            stop_early = False
        else:
            n = int(math.ceil(self.time_budget / dt))
            stop_early = True
        if max_steps is not None:
            n = min(n, int(max_steps))
        out_x = np.empty((n + 1, self.d))
        out_q = np.empty((n + 1, 4))
        taken = _kernels.ROLLOUT_FUNCTIONS[self.backend](
            self._state,
            self._position,
            self._orientation,
            self._phase,
            self.obstacles.packed,
            dt,
            n,
            out_x,
            out_q,
            self._stop(stop_early),
        )
        self.t = taken * dt
        self.u = self.t / self.tau
        if not (np.all(np.isfinite(out_x[: taken + 1])) and np.all(np.isfinite(out_q[: taken + 1]))):
            raise InputError("open_loop: the integration diverged; reduce dt or the obstacle strength.")
        status = (
            self._check_status() if stop_early else ("converged" if self._check_status() == "converged" else "running")
        )
        self.status = status
        t = np.arange(taken + 1) * dt
        return Trajectory(t, out_x[: taken + 1], out_q[: taken + 1] if self.with_rot else None, status, self.backend)

    # ------------------------------------------------------------------ persistence
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The learned parameters as plain arrays (for npz files; no pickle)."""
        return {
            "weights_position": self.wp,
            "weights_orientation": self.wr,
            "duration": np.array(self.duration),
            "n_demos": np.array(self.n_demos),
        }

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        wp = np.asarray(arrays["weights_position"], dtype=float)
        wr = np.asarray(arrays["weights_orientation"], dtype=float)
        if wp.shape != self.wp.shape or wr.shape != self.wr.shape:
            raise InputError(
                f"weights: expected shapes {self.wp.shape} and {self.wr.shape}, got {wp.shape} and {wr.shape}."
            )
        if not (np.all(np.isfinite(wp)) and np.all(np.isfinite(wr))):
            raise InputError("weights: contain NaN or infinite values.")
        self.wp, self.wr = np.ascontiguousarray(wp), np.ascontiguousarray(wr)
        self.duration = float(arrays["duration"])
        self.n_demos = int(arrays["n_demos"])


def _pairs(demos: Demonstration | Sequence[object], arity: int) -> list[Any]:
    """Accept one demonstration (a tuple of arrays or an object) or a sequence of them."""
    if isinstance(demos, tuple) and len(demos) == arity and all(isinstance(a, np.ndarray) for a in demos):
        return [demos]
    if hasattr(demos, "timestamps"):
        return [demos]
    return list(demos)


class PositionDMP(_Primitive):
    """DMP of a d-dimensional position with roto-dilatation invariance.

    Parameters
    ----------
    d : number of dimensions
    config : :class:`DMPConfig`
    backend : "numba" (default when available) or "numpy"
    """

    def __init__(self, d: int = 3, config: DMPConfig | None = None, backend: str | None = None) -> None:
        if not isinstance(d, int) or d < 1:
            raise InputError(f"d: expected a positive integer, got {d!r}.")
        super().__init__(d, False, config, backend)

    def learn(self, demos: tuple[np.ndarray, np.ndarray] | Sequence[tuple[np.ndarray, np.ndarray]]) -> PositionDMP:
        """Learn from ``(t (n,), y (n, d))`` or a sequence of such pairs (one weight fit for all)."""
        items = _pairs(demos, 2)
        samples: list[Sample] = [(np.asarray(t), np.asarray(y), None) for t, y in items]
        self._learn(samples, [f"demonstration {i}" for i in range(len(items))])
        return self

    def reset(
        self,
        x0: np.ndarray,
        g: np.ndarray,
        tau: float | None = None,
        obstacles: Obstacles = None,
        velocity: np.ndarray | None = None,
        time_budget: float | None = None,
    ) -> None:
        """Start a motion from ``x0`` to ``g`` (d,), lasting about ``tau`` s (default: mean demonstration)."""
        self._reset(x0, g, None, None, tau, obstacles, velocity, time_budget)

    def step(
        self,
        dt: float = 1e-3,
        goal: np.ndarray | None = None,
        obstacles: Obstacles = None,
        measured: np.ndarray | None = None,
        substeps: int = 1,
    ) -> StepResult:
        """Advance by ``dt`` s, with an optional new goal (d,), obstacles and measured position (d,)."""
        self._set_goal(goal, None)
        if obstacles is not None:
            self._use_obstacles(obstacles)
        self._measure(measured, None)
        return self._advance(dt, substeps)

    def open_loop(
        self,
        x0: np.ndarray,
        g: np.ndarray,
        tau: float | None = None,
        dt: float = 1e-3,
        duration: float | None = None,
        obstacles: Obstacles = None,
        max_steps: int | None = None,
    ) -> Trajectory:
        """Roll out from ``x0`` to ``g``: for ``duration`` s, or until converged / 3 τ."""
        self.reset(x0, g, tau, obstacles)
        return self._open_loop(dt, duration, max_steps)


class QuaternionDMP(_Primitive):
    """DMP of a unit quaternion (orientation only), on the same canonical system as positions."""

    def __init__(self, config: DMPConfig | None = None, backend: str | None = None) -> None:
        super().__init__(0, True, config, backend)

    def learn(self, demos: tuple[np.ndarray, np.ndarray] | Sequence[tuple[np.ndarray, np.ndarray]]) -> QuaternionDMP:
        """Learn from ``(t (n,), q (n, 4))`` or a sequence of such pairs."""
        items = _pairs(demos, 2)
        samples: list[Sample] = [(np.asarray(t), np.zeros((len(t), 0)), np.asarray(q)) for t, q in items]
        self._learn(samples, [f"demonstration {i}" for i in range(len(items))])
        return self

    def reset(
        self,
        q0: np.ndarray,
        gq: np.ndarray,
        tau: float | None = None,
        velocity: np.ndarray | None = None,
        time_budget: float | None = None,
    ) -> None:
        self._reset(np.zeros(0), np.zeros(0), q0, gq, tau, None, None, time_budget)
        if velocity is not None:
            self.eta[:] = _vector(velocity, 3, "start angular velocity") * self.tau

    def step(
        self, dt: float = 1e-3, goal: np.ndarray | None = None, measured: np.ndarray | None = None, substeps: int = 1
    ) -> StepResult:
        self._set_goal(None, goal)
        self._measure(None, measured)
        return self._advance(dt, substeps)

    def open_loop(
        self,
        q0: np.ndarray,
        gq: np.ndarray,
        tau: float | None = None,
        dt: float = 1e-3,
        duration: float | None = None,
        max_steps: int | None = None,
    ) -> Trajectory:
        self.reset(q0, gq, tau)
        return self._open_loop(dt, duration, max_steps)


class CartesianDMP(_Primitive):
    """DMP of a tool pose: 3-D position + unit quaternion on one shared phase.

    ``learn`` takes :class:`~autosurg.motion.demonstrations.Demonstration` objects or
    ``(t (n,), position (n, 3), quaternion (n, 4))`` tuples; poses are :class:`~autosurg.world.Pose`
    in the world frame. Default rotation for the roto-dilatation: ``"upright"``, which keeps
    world z up for every goal, so lifts over pegs stay lifts and the two arms' mirrored
    demonstrations agree after normalisation (on the synthetic set it halves to thirds the
    spread of the demonstrations about the primitive compared with the paper's ``"minimal"``,
    which ``DMPConfig(rotation="minimal")`` selects).
    """

    def __init__(self, config: DMPConfig | None = None, backend: str | None = None) -> None:
        super().__init__(3, True, config or DMPConfig(rotation="upright"), backend)

    def learn(
        self,
        demos: Demonstration
        | tuple[np.ndarray, np.ndarray, np.ndarray]
        | Sequence[Demonstration | tuple[np.ndarray, np.ndarray, np.ndarray]],
    ) -> CartesianDMP:
        items = _pairs(demos, 3)
        samples: list[Sample] = []
        names: list[str] = []
        for i, item in enumerate(items):
            if hasattr(item, "timestamps"):
                samples.append((item.timestamps, item.position, item.quaternion))
                names.append(getattr(item, "name", f"demonstration {i}"))
            else:
                t, p, q = item
                samples.append((np.asarray(t), np.asarray(p), np.asarray(q)))
                names.append(f"demonstration {i}")
        self._learn(samples, names)
        return self

    def reset(
        self,
        start: Pose,
        goal: Pose,
        tau: float | None = None,
        obstacles: Obstacles = None,
        velocity: np.ndarray | None = None,
        time_budget: float | None = None,
    ) -> None:
        """Start a motion from pose ``start`` to ``goal`` (world frame), lasting about ``tau`` s.

        ``obstacles`` (list of :class:`Superquadric` or an :class:`ObstacleSet`) stay in force
        until a ``step`` passes others; ``velocity`` (3,) m/s is the start linear velocity.
        """
        if not isinstance(start, Pose) or not isinstance(goal, Pose):
            raise InputError(
                f"reset: expected start and goal as Pose, got {type(start).__name__} and {type(goal).__name__}."
            )
        self._reset(
            start.position, goal.position, start.quaternion, goal.quaternion, tau, obstacles, velocity, time_budget
        )

    def set_goal(self, goal: Pose) -> None:
        """Move the goal of the running motion to pose ``goal`` (world frame) without stepping."""
        if not isinstance(goal, Pose):
            raise InputError(f"set_goal: expected a Pose, got {type(goal).__name__}.")
        self._set_goal(goal.position, goal.quaternion)

    def step(
        self,
        dt: float = 1e-3,
        goal: Pose | None = None,
        obstacles: Obstacles = None,
        measured: Pose | None = None,
        substeps: int = 1,
    ) -> StepResult:
        """One control cycle: optional new goal pose, obstacles and measured pose; advance ``dt`` s.

        ``substeps`` > 1 integrates the cycle in smaller steps (a slow controller, fast DMP).
        After the motion ended (``status`` not "running") the state is held.
        """
        if goal is not None:
            self._set_goal(goal.position, goal.quaternion)
        if obstacles is not None:
            self._use_obstacles(obstacles)
        if measured is not None:
            self._measure(measured.position, measured.quaternion)
        return self._advance(dt, substeps)

    def open_loop(
        self,
        start: Pose,
        goal: Pose,
        tau: float | None = None,
        dt: float = 1e-3,
        duration: float | None = None,
        obstacles: Obstacles = None,
        max_steps: int | None = None,
    ) -> Trajectory:
        """Roll out from ``start`` to ``goal``: for ``duration`` s, or until converged / 3 τ."""
        self.reset(start, goal, tau, obstacles)
        return self._open_loop(dt, duration, max_steps)

    def pose(self) -> Pose:
        """The current pose of a started motion."""
        return Pose(self.x.copy(), self.q.copy())
