"""Corrections of grasp commands from what the camera and the jaw say (issue 12).

A grasp target is computed where perception sees the ring, and commanded through the arm's
kinematics, which put the true tool tip 1-3 mm (``dvrk``) from where the arm believes it is.
The pinch tolerates ~2 mm sideways and 0.77 mm too high (:mod:`autosurg.sim.instrument`), so
such an error fails a grasp, and the same command repeated fails the same way. Two
corrections use evidence instead:

* **The instrument in the cloud** (:func:`instrument_offset`): the lowest 40 mm of the
  tool's shaft (a cylinder of radius :data:`SHAFT_RADIUS`) is fitted to the camera's points
  around where the arm believes its wrist is; the offset of the fitted axis from the believed
  wrist is the tool's error *relative to the camera's frame*, the frame the ring is seen in:
  it takes in the arm's kinematic error and the camera calibration's error together, which
  is the error that decides a grasp. Only the part perpendicular to the shaft is observed
  (the shaft is uniform along its axis); along the axis (insertion) the error is not
  measured here. Used online, in the last :data:`ONLINE_RANGE` of an approach to a ring
  (the goal is shifted by the offset seen, bounded by :data:`MAX_OFFSET` and moved at most
  :data:`ONLINE_RATE` fast), and as the evidence of a failed grasp.
* **Adaptive retries** (:func:`choose_retry`): after a failed grasp the next one takes
  another point of the ring (the core circle's grasp angles, best peg score first, at least
  :data:`MIN_ANGLE_CHANGE` from every earlier attempt, reachable, no other peg within
  :data:`PEG_KEEP_OFF`), shifted by the arm's measured offset, and lowered by
  :data:`VERTICAL_STEP` per earlier attempt whose jaw closed on nothing (the tube above the
  jaw ends or beside them: the one error the shaft cannot show). A retry's command differs
  from every earlier command on that ring, both expressed in the ring's frame, by at least
  :data:`MIN_COMMAND_CHANGE` (:func:`command_difference`), or there is no retry.

Everything here is a pure function of arrays, apart from :class:`GraspMemory`, which keeps an
episode's attempts and per-arm offsets. Frames: world (board centre, z up), metres; a tool
pose ``T_world_tip`` (4, 4) has z along the approach, x along the jaw hinge.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from autosurg.awareness import grasp_candidates, grasp_transform
from autosurg.awareness.geometry import JAW_LENGTH, ring_basis, unit
from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS

#: Radius of the instrument's shaft (m): the simulator's tool (an 8.4 mm EndoWrist shaft).
SHAFT_RADIUS = 0.0042
#: Tool tip to the wrist-pitch axis along the tool's approach axis (m): the jaw length and the
#: dVRK's 9.1 mm pitch-to-yaw link; the shaft's axis passes through that point.
TIP_TO_WRIST = JAW_LENGTH + 0.0091
#: Part of the shaft fitted, along its axis from the wrist point (m): clear of the wrist
#: and the jaws below, long enough for the direction (the camera sees one side only).
SHAFT_WINDOW = (0.006, 0.045)
#: Points used for the first direction estimate: within this of the believed wrist (m).
SEARCH_RADIUS = 0.050
#: Points within this of the axis guess are kept for the fit (m): the radius plus the
#: largest error the fit must catch (5 mm) plus 2.8 mm for the guess's tilt.
SELECT_RADIUS = SHAFT_RADIUS + 0.008
#: Fewest points of a fit, and the largest RMS residual of one that counts (m): the depth
#: noise at 0.2 m is 0.36 mm RMS in ``dvrk``, 0.54 mm in ``harsh``, flying pixels add more.
MIN_SHAFT_POINTS = 40
MAX_FIT_RMS = 0.0012
#: A point must lie this high above the board to be the instrument (m): the ring's top is at
#: 3 mm, depth noise and flying pixels at the ring's edges add about 2 mm.
ABOVE_BOARD = 0.006
#: Colour saturation above which a point is a ring or a coloured peg, not the grey tool.
MAX_TOOL_SATURATION = 0.25
#: Largest correction applied (m): more than the ``harsh`` tip error bound (5 mm) is not an
#: error of the arm but a bad fit or another object.
MAX_OFFSET = 0.005
#: The online correction starts when the tool is this close to its goal (m) ...
ONLINE_RANGE = 0.025
#: ... and moves the goal towards the offset seen at most this fast (m/s), i.e. 0.1 mm per
#: 5 ms control cycle: a goal jump would be commanded faster than the joints follow (the
#: insertion moves 0.5 mm per cycle), and one wrong fit must not throw the tool.
ONLINE_RATE = 0.02
#: The offsets of two sightings and the goal agree within this once caught up (m).
ONLINE_STEP = 0.001
#: The online correction stops taking frames once two consecutive sightings of the offset
#: agree within this (m) and the goal has caught up: 3 sigma of the fit's scatter between
#: frames (~0.05 mm at 0.2 m in the unit tests, a few times that with the stereo noise).
ONLINE_AGREEMENT = 0.0003
#: ... and after this many frames in range, seen or not (each costs a capture and the
#: vision pipeline: ~0.1 s of CPU here).
ONLINE_FRAMES = 8
#: A retry's grasp angle differs from every earlier attempt on that ring by at least this
#: (rad): 30 deg moves the grasp point 2 R sin(15 deg) = 3.6 mm along the core circle.
MIN_ANGLE_CHANGE = math.radians(30.0)
#: A retry's command differs from every earlier one on that ring by at least this, both in
#: the ring's frame (m); a new angle always gives 3.6 mm.
MIN_COMMAND_CHANGE = 0.002
#: A peg (other than the one the ring sits on) this close to a grasp point, in the board
#: plane, rules that point out (m): the peg radius and the open jaw's reach beside the tube
#: (L sin 20 deg = 3.5 mm) plus 0.5 mm.
PEG_KEEP_OFF = PEG_RADIUS + JAW_LENGTH * math.sin(math.radians(20.0)) + 0.0005
#: A retry after jaws that closed on nothing is lowered by this per such attempt (m), at most
#: :data:`MAX_LOWERING`: the pinch holds from 0.77 mm too high to 1.5 mm too low, so a
#: 0.7 mm step moves a just-too-high tool into the window without leaving it below.
VERTICAL_STEP = 0.0007
MAX_LOWERING = 0.0014
#: A ring lying on the board is grasped this much below its tube's centre (m): the middle
#: of the pinch's vertical window (0.77 mm too high to 1.5 mm too low), so that an error
#: along the shaft, which the camera does not see, has 1.1 mm either way.
BOARD_LOWERING = (0.0015 - 0.00077) / 2
#: A ring whose centre is this low lies on the board (m): tube radius plus 1.5 mm.
ON_BOARD_HEIGHT = 0.003

Reach = Callable[[np.ndarray], bool]


# ---------------------------------------------------------------- the instrument in the cloud
@dataclass(frozen=True)
class ShaftFit:
    """A fitted shaft: a point on its axis (3,), its unit direction (3,) pointing up the
    shaft (away from the wrist), the points used, the RMS residual (m)."""

    point: np.ndarray
    direction: np.ndarray
    n_points: int
    rms: float


def _saturation(colours: np.ndarray) -> np.ndarray:
    mx, mn = colours.max(axis=1), colours.min(axis=1)
    return (mx - mn) / np.maximum(mx, 1e-6)


def tool_points(
    points: np.ndarray,
    colours: np.ndarray | None,
    wrist: np.ndarray,
    pegs: dict[str, tuple[float, float]],
    others: tuple = (),
) -> np.ndarray:
    """Cloud points (N, 3) that may belong to the instrument near ``wrist`` (3,): within
    :data:`SEARCH_RADIUS` of it, :data:`ABOVE_BOARD` above the board, grey (not a ring or a
    coloured peg), off the pegs' cylinders and off the other instruments' shafts (``others``:
    (wrist point, direction) of each, points within :data:`SELECT_RADIUS` of those axes
    above their wrists dropped: at a hand-over the two shafts are 14 mm apart)."""
    p = np.asarray(points, float)
    for w2, u2 in others:
        u2 = unit(u2)
        s2 = (p - w2) @ u2
        p = p[~((s2 > -0.01) & (_line_distance(p, np.asarray(w2, float), u2) < SELECT_RADIUS))]
    keep = (np.linalg.norm(p - wrist, axis=1) < SEARCH_RADIUS) & (p[:, 2] > ABOVE_BOARD)
    if colours is not None and len(colours) == len(p):
        keep &= _saturation(np.asarray(colours, float)) < MAX_TOOL_SATURATION
    for xy in pegs.values():
        keep &= ~((np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1]) < PEG_RADIUS + 0.002) & (p[:, 2] < PEG_HEIGHT + 0.002))
    return p[keep]


def _line_distance(p: np.ndarray, a: np.ndarray, u: np.ndarray) -> np.ndarray:
    d = p - a
    return np.linalg.norm(d - np.outer(d @ u, u), axis=1)


#: The frame the shaft's axis is fitted in: a point on the guessed axis (3,), the guessed
#: direction (3,) and two unit vectors (3,) orthogonal to it and to each other.
_AxisFrame = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _shaft_axis(x: np.ndarray, frame: _AxisFrame) -> tuple[np.ndarray, np.ndarray]:
    """The axis (point (3,), unit direction (3,)) of parameters ``x`` (4,): the point moved
    by x[0], x[1] and the direction tilted by x[2], x[3] along the frame's two normals."""
    a, u, e1, e2 = frame
    return a + x[0] * e1 + x[1] * e2, unit(u + x[2] * e1 + x[3] * e2)


def _shaft_residual(x: np.ndarray, frame: _AxisFrame, points: np.ndarray, radius: float) -> np.ndarray:
    """Distance of ``points`` (n, 3) from the axis of ``x`` less the shaft's radius (n,)."""
    c, d = _shaft_axis(x, frame)
    return _line_distance(points, c, d) - radius


def fit_shaft(points: np.ndarray, wrist: np.ndarray, up: np.ndarray, radius: float = SHAFT_RADIUS) -> ShaftFit | None:
    """Fit a cylinder of known ``radius`` to the shaft points above ``wrist`` (3,).

    ``up`` (3,) is the guess of the shaft direction (away from the wrist). Points within
    :data:`SELECT_RADIUS` of the guessed axis and in :data:`SHAFT_WINDOW` along it are kept,
    the axis (a point in the plane through ``wrist`` orthogonal to the guess, two tilts) is
    fitted by robust least squares of ``|distance to axis| - radius``, and the selection is
    made again around the fit once. None with fewer than :data:`MIN_SHAFT_POINTS` points or an
    RMS residual above :data:`MAX_FIT_RMS`.
    """
    from scipy.optimize import least_squares

    p = np.asarray(points, float)
    a, u = np.asarray(wrist, float), unit(up)
    fit = None
    for _ in range(2):
        s = (p - a) @ u
        sel = p[(s > SHAFT_WINDOW[0]) & (s < SHAFT_WINDOW[1]) & (_line_distance(p, a, u) < SELECT_RADIUS)]
        if len(sel) < MIN_SHAFT_POINTS:
            return None
        e1 = unit(np.cross(u, [1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.cross(u, [0.0, 1.0, 0.0]))
        frame = (a, u, e1, np.cross(u, e1))
        res = least_squares(_shaft_residual, np.zeros(4), args=(frame, sel, radius), loss="soft_l1", f_scale=0.0005)
        c, d = _shaft_axis(res.x, frame)
        r = _shaft_residual(res.x, frame, sel, radius)
        inl = np.abs(r) < 3 * MAX_FIT_RMS
        fit = ShaftFit(c, d, int(inl.sum()), float(np.sqrt(np.mean(r[inl] ** 2))) if inl.any() else math.inf)
        a, u = c, d
    if fit is None or fit.n_points < MIN_SHAFT_POINTS or fit.rms > MAX_FIT_RMS:
        return None
    return fit


def believed_wrist(T_world_tip: np.ndarray) -> np.ndarray:
    """An approximate wrist point (3,): :data:`TIP_TO_WRIST` back along the approach (exact
    only with the wrist yaw at zero; the supervisor uses the arm's kinematics when it has them)."""
    return T_world_tip[:3, 3] - TIP_TO_WRIST * T_world_tip[:3, 2]


@dataclass(frozen=True)
class OffsetMeasurement:
    """The tool's offset seen by the camera: ``offset`` (3,) world frame, true (seen) minus
    believed wrist position, perpendicular to the shaft (the part along it is not observed:
    the shaft is uniform along its axis, and its end and the wrist are seen too poorly to
    place it); ``shaft`` the fit behind it."""

    offset: np.ndarray
    shaft: ShaftFit

    def to_json(self) -> dict:
        return {
            "offset_mm": [round(float(v) * 1000, 2) for v in self.offset],
            "offset_norm_mm": round(float(np.linalg.norm(self.offset)) * 1000, 2),
            "shaft_points": self.shaft.n_points,
            "shaft_rms_mm": round(self.shaft.rms * 1000, 3),
            "source": "instrument shaft fitted in the camera's cloud (perpendicular to the shaft)",
        }


def instrument_offset(
    points: np.ndarray,
    colours: np.ndarray | None,
    wrist: np.ndarray,
    shaft_up: np.ndarray,
    pegs: dict[str, tuple[float, float]],
    others: tuple = (),
) -> OffsetMeasurement | None:
    """Where the camera sees the tool against where the arm believes it is.

    Parameters
    ----------
    points, colours : (N, 3) world-frame cloud and its colours in [0, 1] (or None)
    wrist : (3,) the believed wrist point (where the shaft's axis meets the wrist-pitch
        axis), world frame
    shaft_up : (3,) believed shaft direction, away from the wrist (towards the remote centre)
    pegs : peg name -> (x, y), their cylinders are left out
    others : (wrist point, shaft direction) of the other instruments, their points left out

    Returns
    -------
    OffsetMeasurement (unbounded: the caller bounds it) or None when the shaft is not seen
    well enough. The tool's rotation error (< 1 deg) is neglected: the tip's offset is the
    wrist's to within 19 mm x sin(1 deg) = 0.3 mm.
    """
    w = np.asarray(wrist, float)
    # the colours go with the points: filter them together before the others' shafts
    pts = tool_points(points, colours, w, pegs)
    if others:
        pts = tool_points(pts, None, w, {}, others)
    fit = fit_shaft(pts, w, shaft_up)
    if fit is None:
        return None
    d = w - fit.point
    closest = fit.point + (d @ fit.direction) * fit.direction
    return OffsetMeasurement(closest - w, fit)


def bounded(offset: np.ndarray, limit: float = MAX_OFFSET) -> np.ndarray:
    """``offset`` (3,) scaled down to at most ``limit`` long."""
    n = float(np.linalg.norm(offset))
    return np.asarray(offset, float) * (1.0 if n <= limit else limit / n)


def rate_limited(current: np.ndarray, wanted: np.ndarray, step: float) -> np.ndarray:
    """Move ``current`` (3,) towards ``wanted`` (3,) by at most ``step``."""
    d = np.asarray(wanted, float) - current
    n = float(np.linalg.norm(d))
    return np.asarray(wanted, float) if n <= step else current + d * (step / n)


def shifted(T_world_tip: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """The command that puts the true tip at ``T_world_tip`` when the tool sits ``offset``
    (3,) from where the arm believes: the target moved by ``-offset``."""
    T = np.array(T_world_tip, float)
    T[:3, 3] -= offset
    return T


# ---------------------------------------------------------------- adaptive retries
@dataclass
class GraspAttempt:
    """One grasp of a ring: the ring as seen when it was chosen (centre, normal), the grasp
    angle, the last command (4, 4, believed frame), the lowering (m), the tool offset known
    at the start (``prior_offset``) and applied at the end (``applied_offset``, (3,) world),
    the camera's last sighting of the tool (``seen``, from ``frames`` frames), and what was
    found at the close: the measured tool pose, the jaw angle reading (rad), whether it
    held, and where the ring was seen after a failure (``centre_after``)."""

    ring: str
    arm: str
    angle: float
    centre: np.ndarray
    normal: np.ndarray
    command: np.ndarray
    lowering: float = 0.0
    prior_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    applied_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    seen: OffsetMeasurement | None = None
    frames: int = 0
    measured: np.ndarray | None = None
    jaw: float | None = None
    held: bool | None = None
    centre_after: np.ndarray | None = None
    handover: bool = False

    def command_in_ring(self) -> np.ndarray:
        """The commanded tip position in the ring's frame at the time (3,)."""
        return in_ring_frame(self.command[:3, 3], self.centre, self.normal)


def in_ring_frame(p: np.ndarray, centre: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """World point ``p`` (3,) in the frame of :func:`ring_basis` at ``centre`` (3,)."""
    e1, e2, n = ring_basis(normal)
    d = np.asarray(p, float) - centre
    return np.array([d @ e1, d @ e2, d @ n])


def command_difference(
    command: np.ndarray, centre: np.ndarray, normal: np.ndarray, earlier: list[GraspAttempt]
) -> float:
    """Smallest distance (m) between a command (4, 4) and every earlier command on the ring,
    all in the ring's frame (so the same grasp of a ring that moved counts as the same);
    inf without earlier attempts."""
    mine = in_ring_frame(command[:3, 3], centre, normal)
    return min((float(np.linalg.norm(mine - a.command_in_ring())) for a in earlier), default=math.inf)


def closed_on_nothing(attempt: GraspAttempt, hold_angle: float) -> bool:
    """The jaw of a failed attempt closed below ``hold_angle`` (nothing between the jaws)."""
    return attempt.held is False and attempt.jaw is not None and attempt.jaw < hold_angle


def lowering_after(earlier: list[GraspAttempt], hold_angle: float) -> float:
    """How much lower the next grasp goes (m): :data:`VERTICAL_STEP` per earlier attempt whose
    jaw closed on nothing, at most :data:`MAX_LOWERING`."""
    return min(VERTICAL_STEP * sum(closed_on_nothing(a, hold_angle) for a in earlier), MAX_LOWERING)


def handover_turn(failed: int) -> float | None:
    """Turn (rad) of a hand-over grasp from the point opposite the main arm's after ``failed``
    failed hand-over grasps: 0, then +-:data:`MIN_ANGLE_CHANGE`, +-2x, +-3x (90 deg, which
    keeps the free arm's jaws a quarter of the circle, 9.9 mm, from the main arm's); None
    after those seven (no point left that differs from every earlier one)."""
    k = (failed + 1) // 2
    if k * MIN_ANGLE_CHANGE > math.pi / 2 + 1e-9:
        return None
    return (1.0 if failed % 2 else -1.0) * k * MIN_ANGLE_CHANGE


def clear_of_pegs(point: np.ndarray, pegs: dict[str, tuple[float, float]], own_peg: str | None = None) -> bool:
    """No peg but ``own_peg`` (the one the ring sits on) within :data:`PEG_KEEP_OFF` of
    ``point`` (3,) in the board plane."""
    return all(math.hypot(point[0] - xy[0], point[1] - xy[1]) >= PEG_KEEP_OFF for p, xy in pegs.items() if p != own_peg)


@dataclass(frozen=True)
class GraspChoice:
    """A grasp command: ``command`` (4, 4, believed frame), the ring-frame target
    ``target`` (4, 4, where the true tip should go), its angle (rad), the offset applied (3,),
    the lowering (m) and the smallest difference from the earlier commands (m, inf if none)."""

    command: np.ndarray
    target: np.ndarray
    angle: float
    offset: np.ndarray
    lowering: float
    difference: float


def choose_grasp(
    centre: np.ndarray,
    normal: np.ndarray,
    pegs: dict[str, tuple[float, float]],
    points: np.ndarray | None,
    reach: Reach | None,
    offset: np.ndarray,
    earlier: list[GraspAttempt],
    hold_angle: float,
    own_peg: str | None = None,
    base_lowering: float = 0.0,
) -> GraspChoice | None:
    """The next grasp of a ring.

    Without earlier attempts: the best reachable grasp by the paper's peg score, shifted by
    the arm's known ``offset`` (3,). With earlier attempts (a retry): a grasp angle at least
    :data:`MIN_ANGLE_CHANGE` from each of theirs, clear of the pegs, shifted and lowered
    (:func:`lowering_after`), whose command differs from each earlier one by at least
    :data:`MIN_COMMAND_CHANGE`. ``base_lowering`` (m): the lowering with which the arm's
    last grasp held (the error along the shaft, which the camera does not see, varies
    slowly too), added to every attempt. None when no candidate qualifies.
    """
    offset = np.asarray(offset, float)
    lower = min(base_lowering + (lowering_after(earlier, hold_angle) if earlier else 0.0), MAX_LOWERING)
    for a in grasp_candidates(centre, normal, pegs, points):
        if earlier and any(abs(math.remainder(a - e.angle, 2 * math.pi)) < MIN_ANGLE_CHANGE for e in earlier):
            continue
        target = grasp_transform(centre, normal, a)
        if earlier and not clear_of_pegs(target[:3, 3], pegs, own_peg):
            continue
        target[:3, 3] -= lower * unit(normal)
        command = shifted(target, offset)
        if reach is not None and not reach(command):
            continue
        diff = command_difference(command, centre, normal, earlier)
        if diff < MIN_COMMAND_CHANGE:
            continue
        return GraspChoice(command, target, a, offset, lower, diff)
    return None


@dataclass
class GraspMemory:
    """An episode's grasp attempts per ring and the latest tool offset per arm seen by the
    camera (the static error of a dVRK varies slowly over the workspace, so an arm's offset
    seen at one ring is the best prior at the next)."""

    attempts: dict[str, list[GraspAttempt]] = field(default_factory=dict)
    offsets: dict[str, np.ndarray] = field(default_factory=dict)
    #: arm -> the lowering (m) of its last grasp that held
    lowerings: dict[str, float] = field(default_factory=dict)

    def earlier(self, ring: str) -> list[GraspAttempt]:
        """Failed attempts on ``ring`` since it was last held."""
        out: list[GraspAttempt] = []
        for a in self.attempts.get(ring, []):
            out = [] if a.held else out + [a]
        return out

    def add(self, attempt: GraspAttempt) -> None:
        self.attempts.setdefault(attempt.ring, []).append(attempt)
        if attempt.held:
            self.lowerings[attempt.arm] = attempt.lowering

    def offset(self, arm: str) -> np.ndarray:
        return self.offsets.get(arm, np.zeros(3))


__all__ = [
    "BOARD_LOWERING",
    "GraspAttempt",
    "GraspChoice",
    "ON_BOARD_HEIGHT",
    "GraspMemory",
    "MAX_OFFSET",
    "MIN_ANGLE_CHANGE",
    "MIN_COMMAND_CHANGE",
    "OffsetMeasurement",
    "ONLINE_AGREEMENT",
    "ONLINE_FRAMES",
    "ONLINE_RANGE",
    "ONLINE_RATE",
    "ONLINE_STEP",
    "PEG_KEEP_OFF",
    "SHAFT_RADIUS",
    "ShaftFit",
    "VERTICAL_STEP",
    "believed_wrist",
    "bounded",
    "choose_grasp",
    "clear_of_pegs",
    "closed_on_nothing",
    "command_difference",
    "fit_shaft",
    "handover_turn",
    "in_ring_frame",
    "instrument_offset",
    "lowering_after",
    "rate_limited",
    "shifted",
    "tool_points",
]
