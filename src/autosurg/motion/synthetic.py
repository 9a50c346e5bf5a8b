"""Synthetic, human-like demonstrations of the peg-and-ring gestures (a stand-in for teleoperation logs).

The paper learned its primitives from 3 users x 5 trials of the full task, rings in the order
red, green, blue, yellow, each always transferred between the arms: 120 executions of
``move(Arm,ring,Color)`` (grasping at the start and during the transfer), 60 of
``move(Arm,center)`` and 60 of ``move(Arm,peg,Color)``. We have no recordings, so this module
simulates that protocol in the world frame of DESIGN.md (board centre, z up; PSM1 serves x < 0,
PSM2 x > 0; pegs at ``DEFAULT_PEGS``, 25 mm tall).

Model of one reach from pose A to pose B (all parameters are drawn from a seeded generator;
every file records the seed, user and trial):

* path: a cubic Bézier curve ``A, A + h₁ẑ + c·L·n, B + h₂ẑ + c·L·n, B`` (L = |B − A|, n the
  horizontal normal of the move): it leaves and arrives vertically and lifts over the pegs —
  its apex clears ``PEG_HEIGHT + lift`` — and bows sideways by the user's curvature ``c``;
* timing: duration ``T = reaction + path length / speed`` (x (1 + jitter)), a minimum-jerk time
  law warped by a monotone hesitation term (larger for less dexterous users);
* orientation: slerp from A's to B's tool orientation on the same time law, plus a slow wrist
  wobble that vanishes at both ends; tool orientations point the jaw down at rings and pegs and
  tilt it towards the other arm at the hand-over;
* jaw: opens (≈ 50°) on the way to a ring, stays closed (≈ 0) while carrying one;
* physiological tremor: two sinusoids per axis at 8-12 Hz, amplitude ≈ 0.1 mm (user-scaled),
  slowly modulated; encoder noise 10 µm;
* sampling like a dVRK log: nominal 200 Hz with 10 % timing jitter and 1 % dropped samples,
  first and last samples kept.

The three :class:`UserModel` defaults (expert, intermediate, novice) differ in speed, curvature,
lift, tremor and hesitation; their numbers are our choice, not measured data.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from autosurg.world import InputError
from autosurg.world.rotations import quat_conj, quat_exp, quat_log, quat_mul
from autosurg.world.scene import (
    DEFAULT_HOMES,
    DEFAULT_PEGS,
    HANDOVER_POINT,
    PEG_HEIGHT,
    RING_MAJOR_RADIUS,
    RING_TUBE_RADIUS,
)

from .demonstrations import Demonstration, save_demonstration

#: Ring start positions of the demonstration protocol (each ring on the side opposite its peg).
RING_STARTS: dict[str, tuple[float, float]] = {
    "red": (0.045, 0.010),
    "green": (-0.045, 0.010),
    "blue": (0.075, -0.008),
    "yellow": (-0.075, -0.008),
}
RING_ORDER: tuple[str, ...] = ("red", "green", "blue", "yellow")


@dataclass(frozen=True)
class UserModel:
    """Dexterity of one simulated user (SI units)."""

    name: str
    speed: float  # mean transport speed along the path, m/s
    reaction: float  # fixed part of each gesture's duration, s
    curvature: float  # sideways bow as a fraction of the move length
    lift: float  # clearance above the peg tops at the apex, m
    tremor: float  # tremor amplitude, m
    hesitation: float  # 0..0.6, strength of the velocity dip in the time law
    jitter: float  # relative spread of durations between trials
    wobble_deg: float  # wrist wobble amplitude, degrees


DEFAULT_USERS: tuple[UserModel, ...] = (
    UserModel(
        "expert",
        speed=0.09,
        reaction=0.45,
        curvature=0.04,
        lift=0.008,
        tremor=0.7e-4,
        hesitation=0.05,
        jitter=0.06,
        wobble_deg=2.0,
    ),
    UserModel(
        "intermediate",
        speed=0.07,
        reaction=0.6,
        curvature=0.08,
        lift=0.011,
        tremor=1.0e-4,
        hesitation=0.15,
        jitter=0.10,
        wobble_deg=4.0,
    ),
    UserModel(
        "novice",
        speed=0.05,
        reaction=0.8,
        curvature=0.13,
        lift=0.015,
        tremor=1.4e-4,
        hesitation=0.30,
        jitter=0.15,
        wobble_deg=7.0,
    ),
)


def _rot_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


#: Tool pointing down (tool z along −world z): π about world x.
_DOWN = _rot_quat(np.array([1.0, 0, 0]), math.pi)


def tool_down(yaw: float) -> np.ndarray:
    """Quaternion of a tool pointing down with the jaw turned by ``yaw`` about world z."""
    return quat_mul(_rot_quat(np.array([0, 0, 1.0]), yaw), _DOWN)


def _slerp(q0: np.ndarray, q1: np.ndarray, w: np.ndarray) -> np.ndarray:
    if q0 @ q1 < 0:
        q1 = -q1
    rel = quat_log(quat_mul(q1, quat_conj(q0)))
    return quat_mul(quat_exp(w[:, None] * rel), q0[None])


@dataclass
class DemoGenerator:
    """Generates the 240 executions of the protocol (see the module docstring).

    Parameters
    ----------
    seed : seed of ``numpy.random.default_rng``; recorded in every file
    users : the simulated users (default: expert, intermediate, novice)
    trials : trials per user (paper: 5)
    rate_hz : nominal logging rate
    """

    seed: int = 0
    users: tuple[UserModel, ...] = DEFAULT_USERS
    trials: int = 5
    rate_hz: float = 200.0
    pegs: dict[str, tuple[float, float]] = field(default_factory=lambda: dict(DEFAULT_PEGS))

    def __post_init__(self) -> None:
        if not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed: expected a non-negative integer, got {self.seed!r}.")
        if self.trials < 1 or self.rate_hz <= 0:
            raise InputError("trials and rate_hz must be positive.")
        self.rng = np.random.default_rng(self.seed)

    # ------------------------------------------------------------------ protocol
    def generate(self) -> list[Demonstration]:
        demos: list[Demonstration] = []
        for user in self.users:
            for trial in range(1, self.trials + 1):
                demos += self._trial(user, trial)
        return demos

    def _grasp_point(self, centre: np.ndarray) -> np.ndarray:
        """Ring point farthest from the pegs (the SA rule of the paper), at tube height."""
        ang = np.linspace(0, 2 * np.pi, 72, endpoint=False)
        pts = centre[None] + RING_MAJOR_RADIUS * np.stack([np.cos(ang), np.sin(ang)], 1)
        pegs = np.array(list(self.pegs.values()))
        score = np.sum(np.sum((pts[:, None] - pegs[None]) ** 2, axis=2), axis=1)
        p = pts[int(np.argmax(score))]
        return np.array([p[0], p[1], RING_TUBE_RADIUS])

    def _trial(self, user: UserModel, trial: int) -> list[Demonstration]:
        rng = self.rng
        pose = {
            arm: (np.array(DEFAULT_HOMES[arm]) + rng.normal(0, 0.003, 3), tool_down(rng.normal(0, 0.2)))
            for arm in ("psm1", "psm2")
        }
        clock = 0.0
        out: list[Demonstration] = []
        for colour in RING_ORDER:
            ring_xy = np.array(RING_STARTS[colour]) + rng.normal(0, 0.0015, 2)
            main = "psm2" if ring_xy[0] > 0 else "psm1"
            other = "psm1" if main == "psm2" else "psm2"
            toward = -1.0 if main == "psm2" else 1.0  # direction (x) from the main arm to the other arm
            # 1. main arm reaches the ring
            grasp = self._grasp_point(ring_xy)
            radial = grasp[:2] - ring_xy
            goal_q = tool_down(math.atan2(radial[1], radial[0]) + rng.normal(0, 0.1))
            # (gesture, arm, colour of the ring or peg or None, goal position, goal quaternion, opening)
            steps: list[tuple[str, str, str | None, np.ndarray, np.ndarray, bool]] = [
                ("move_ring", main, colour, grasp, goal_q, True)
            ]
            # 2. main arm brings it to the centre, ring centre at the hand-over point
            hand = np.array(HANDOVER_POINT) + rng.normal(0, 0.001, 3)
            main_at = hand + np.array([-toward * RING_MAJOR_RADIUS, 0, 0])

            def tilt(sgn: float) -> np.ndarray:
                return quat_mul(
                    _rot_quat(np.array([0, 1.0, 0]), sgn * math.radians(50) + rng.normal(0, 0.05)),
                    tool_down(rng.normal(0, 0.1)),
                )

            steps.append(("move_center", main, None, main_at, tilt(toward), False))
            # 3. the other arm reaches the opposite point of the ring
            other_at = hand + np.array([toward * RING_MAJOR_RADIUS, 0, 0])
            steps.append(("move_ring", other, colour, other_at, tilt(-toward), True))
            # 4. the other arm places it above its peg (ring centre over the peg)
            peg = np.array(self.pegs[colour])
            side = np.sign(peg[0]) or 1.0
            place = np.array([peg[0] + side * RING_MAJOR_RADIUS, peg[1], PEG_HEIGHT + 0.006]) + rng.normal(0, 0.0007, 3)
            steps.append(("move_peg", other, colour, place, tool_down(rng.normal(0, 0.15)), False))
            for gesture, arm, target_colour, goal_p, gq, opening in steps:
                start_p, start_q = pose[arm]
                demo = self._reach(
                    user, trial, gesture, arm, target_colour, start_p, start_q, goal_p, gq, opening, clock
                )
                out.append(demo)
                clock = float(demo.timestamps[-1]) + rng.uniform(0.3, 1.2)  # grasp / release between gestures
                pose[arm] = (goal_p, gq)
            # after the hand-over the releasing arm withdraws towards its home (not a recorded gesture)
            pose[main] = (np.array(DEFAULT_HOMES[main]) + rng.normal(0, 0.004, 3), tool_down(rng.normal(0, 0.2)))
        return out

    # ------------------------------------------------------------------ one reach
    def _reach(
        self,
        user: UserModel,
        trial: int,
        gesture: str,
        arm: str,
        colour: str | None,
        a: np.ndarray,
        qa: np.ndarray,
        b: np.ndarray,
        qb: np.ndarray,
        opening: bool,
        t0: float,
    ) -> Demonstration:
        rng = self.rng
        L = float(np.linalg.norm(b - a))
        horiz = (b - a)[:2]
        n_lat = np.array([-horiz[1], horiz[0], 0.0]) / max(np.linalg.norm(horiz), 1e-9)
        side = 1.0 if arm == "psm1" else -1.0  # each arm bows its own way, like a wrist would
        bow = side * user.curvature * (1 + 0.25 * rng.normal()) * L
        z_top = max(PEG_HEIGHT + user.lift * (1 + 0.2 * rng.normal()), max(a[2], b[2]) + 0.006)
        H = max(z_top - 0.5 * (a[2] + b[2]), 0.0) / 0.75
        asym = 1 + 0.15 * rng.normal()
        P = np.stack([a, a + np.array([0, 0, H * asym]) + bow * n_lat, b + np.array([0, 0, H / asym]) + bow * n_lat, b])
        # path length of the Bézier for the duration
        uu = np.linspace(0, 1, 200)
        curve = _bezier(P, uu)
        length = float(np.sum(np.linalg.norm(np.diff(curve, axis=0), axis=1)))
        T = (user.reaction + length / user.speed) * max(0.5, 1 + user.jitter * rng.normal())
        # sampling times like a dVRK log
        dt = 1.0 / self.rate_hz
        n = int(math.floor(T / dt))
        ts = np.arange(n + 1) * dt + rng.normal(0, 0.1 * dt, n + 1)
        ts[0] = 0.0
        keep = rng.random(n + 1) > 0.01
        keep[0] = True
        ts = np.sort(ts[keep & (ts > -1) & (ts < T - 0.5 * dt)])
        ts = np.unique(np.concatenate([ts, [T]]))
        tau = ts / T
        # time law: minimum jerk of a monotone warped clock (hesitation)
        eps = user.hesitation * rng.uniform(0.5, 1.0)
        phase0 = rng.uniform(0, 1)
        w = tau + eps * (
            np.sin(2 * np.pi * (tau + phase0))
            - np.sin(2 * np.pi * phase0)
            - tau * (np.sin(2 * np.pi * (1 + phase0)) - np.sin(2 * np.pi * phase0))
        ) / (2 * np.pi * 1.2)
        w = np.clip(np.maximum.accumulate(w), 0, 1)
        sig = 10 * w**3 - 15 * w**4 + 6 * w**5
        pos = _bezier(P, sig)
        # tremor and encoder noise
        env = 1 + 0.3 * np.sin(2 * np.pi * rng.uniform(0.3, 0.8) * ts + rng.uniform(0, 6.3))
        trem = np.zeros_like(pos)
        for k in range(3):
            for _ in range(2):
                trem[:, k] += (
                    user.tremor / math.sqrt(2) * np.sin(2 * np.pi * rng.uniform(8, 12) * ts + rng.uniform(0, 6.3))
                )
        pos = pos + env[:, None] * trem + rng.normal(0, 1e-5, pos.shape)
        # orientation: slerp on a slightly shifted law + wobble vanishing at both ends
        lag = rng.uniform(-0.08, 0.08)
        so = np.clip(sig + lag * np.sin(np.pi * sig), 0, 1)
        q = _slerp(qa, qb, so)
        wob_axis = rng.normal(size=3)
        wob = math.radians(user.wobble_deg) * np.sin(np.pi * sig) ** 2 * np.sin(2 * np.pi * rng.uniform(0.8, 1.8) * ts)
        q = quat_mul(quat_exp(wob[:, None] * wob_axis / np.linalg.norm(wob_axis)), q)
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        # jaw
        if opening:
            on, off = rng.uniform(0.15, 0.35), rng.uniform(0.45, 0.7)
            ramp = np.clip((sig - on) / (off - on), 0, 1)
            jaw = math.radians(50) * (3 * ramp**2 - 2 * ramp**3) + rng.normal(0, 0.005, ts.shape)
        else:
            jaw = rng.normal(0.0, 0.005, ts.shape)
        meta = {
            "gesture": gesture,
            "action": _action(gesture, arm, colour),
            "arm": arm,
            "target": colour,
            "user": user.name,
            "trial": trial,
            "seed": self.seed,
            "frame": "world",
            "generator": "autosurg.motion.synthetic",
        }
        return Demonstration(t0 + ts, pos, q, jaw, meta=meta)

    def parameters(self) -> dict:
        """Everything needed to regenerate the set (written to the manifest)."""
        return {
            "seed": self.seed,
            "trials": self.trials,
            "rate_hz": self.rate_hz,
            "users": [asdict(u) for u in self.users],
            "ring_starts": RING_STARTS,
            "ring_order": RING_ORDER,
            "pegs": self.pegs,
        }


def _bezier(P: np.ndarray, u: np.ndarray) -> np.ndarray:
    u = np.asarray(u)[:, None]
    return (1 - u) ** 3 * P[0] + 3 * (1 - u) ** 2 * u * P[1] + 3 * (1 - u) * u**2 * P[2] + u**3 * P[3]


def _action(gesture: str, arm: str, colour: str | None) -> str:
    if gesture == "move_center":
        return f"move({arm},center)"
    return f"move({arm},{gesture.split('_')[1]},{colour})"


def generate_demonstrations(seed: int = 0, out: str | Path | None = None, fmt: str = "npz") -> list[Demonstration]:
    """Generate the protocol's 240 demonstrations; with ``out``, also write one file each plus ``manifest.json``.

    Files: ``OUT/<gesture>/<user>_trial<k>_<NNN>_<action>.<fmt>``.
    """
    import json

    gen = DemoGenerator(seed=seed)
    demos = gen.generate()
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: exists and is not a directory.")
        names = []
        for i, d in enumerate(demos):
            m = d.meta
            action = m["action"].replace("(", "_").replace(")", "").replace(",", "_")
            p = out / m["gesture"] / f"{m['user']}_trial{m['trial']}_{i:03d}_{action}.{fmt}"
            save_demonstration(d, p)
            names.append(str(p.relative_to(out)))
        manifest = {"generator": "autosurg.motion.synthetic", "parameters": gen.parameters(), "files": names}
        (out / "manifest.json").write_text(json.dumps(manifest, indent=1, default=list) + "\n")
    return demos
