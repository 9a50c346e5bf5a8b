"""``autosurg bench vision``: per-frame time and accuracy of the vision pipeline, hand-eye error.

Row ``frame_640x480``: median wall time of :meth:`Vision.process` on a 640x480 frame once the
static scene is known (the paper estimates plane and pegs on the first frame only; that
first-frame time is reported as ``first_frame_median_s``), and accuracy over ``scenes``
random scenes against the renderer's ground truth: median and 95th-percentile ring-centre
error (mm), median normal error (deg), detection rate of the rings in view, false
detections of rings not in view.

Row ``hand_eye`` (MuJoCo, :mod:`autosurg.bench.handeye_sim`): PSM1 carries the simulator's
four-sphere calibration target through :data:`HAND_EYE_POSES` well-spread poses (servoed,
settled), the endoscope camera (D435-like noise) sees it, and
:func:`autosurg.perception.handeye.calibrate_from_views` solves from the frames and the
arm's measured tool poses; over :data:`HAND_EYE_RUNS` seeded runs (medians):
``calibration_error_mm`` = camera position error against the simulator's camera,
``rotation_error_deg``, ``board_point_error_mm`` (mean displacement of board points mapped
through the estimate instead of the truth: what a perceived position is off by),
``calibration_error_ideal_camera_mm`` (the same runs with noise-free frames),
``calibration_error_kinematic_noise_mm`` (the noisy-camera views re-solved with 0.5 mm
Gaussian error per axis on the reported tool positions: a real arm's kinematics are not
exact), ``poses`` (views used per calibration) and ``poses_visited``; ``median_s`` is the
solve time (detection in every frame + solver), ``run_wall_median_s`` a whole run with the
arm's motion.

Row ``hand_eye_analytic`` (secondary, NOT the simulator scene): the same solver on a sphere
target rendered by the analytic ray-caster :mod:`autosurg.perception.synthetic` at 12 random
tool poses, seen from the simulator camera's pose and intrinsics; same keys (camera position
error as ``calibration_error_mm``).

Rows ``calibration/ideal``, ``calibration/dvrk``, ``calibration/harsh`` (MuJoCo,
:mod:`autosurg.bench.calibration`): the calibration at start (camera pose and both arms'
kinematic corrections, :func:`autosurg.execution.calibration.calibrate_at_start`) over
:data:`autosurg.bench.calibration.SEEDS` seeded worlds of each profile, scored against the
simulator's truth: camera board-point error, per-arm residual tip error of the corrected
arms at grasp-like poses (median, p95, max, vertical separately), the error before
correction, simulated time, wall time (``median_s``).

Frames come from the MuJoCo simulator's camera (``autosurg.sim``) when it is installed, else
from the analytic ray-cast renderer :mod:`autosurg.perception.synthetic`; the ``renderer``
column says which.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from autosurg.perception import CameraImage, Vision
from autosurg.perception.handeye import calibrate_hand_eye, pose_error
from autosurg.perception.synthetic import (
    DEFAULT_T_WORLD_CAMERA,
    D435_640x480,
    SyntheticCamera,
    SyntheticScene,
    random_tool_poses,
    simulate_hand_eye,
)
from autosurg.world import RING_COLOURS, Scenario, parse_scenario
from autosurg.world.scene import BOARD_SIZE, DEFAULT_PEGS, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

SCENES = 50
SEED = 2020
#: Tool-position error (m, 1 sigma per axis) of the second hand-eye figure.
KINEMATIC_NOISE = 0.0005
#: Views with the target seen per simulator calibration, and calibration runs.
HAND_EYE_POSES = 16
HAND_EYE_RUNS = 5


@dataclass
class Shot:
    """One rendered scene: frames as clouds, the camera, and ground truth (world frame).

    ``T_world_camera`` is the pose the clouds were back-projected with (with an error model,
    the hand-eye estimate; ``calibration`` then summarises it against the truth)."""

    renderer: str
    clouds: list[tuple[np.ndarray, np.ndarray]]
    T_world_camera: np.ndarray
    truth: dict[str, tuple[np.ndarray, np.ndarray]]  # ring colour in view -> (centre, normal)
    pegs: dict[str, tuple[float, float]]
    not_in_view: list[str] = field(default_factory=list)
    realism: str = "ideal"
    calibration: dict | None = None
    images: list = field(default_factory=list)  # perception.CameraImage per cloud (simulator only)


def sim_available() -> bool:
    """True when the MuJoCo simulator's camera can be imported."""
    try:
        import autosurg.sim.camera  # noqa: F401
        from autosurg.sim.world import SimWorld  # noqa: F401
    except Exception:  # noqa: BLE001 - any import failure means: not available
        return False
    return True


def render(
    scenario: Scenario,
    seed: int,
    renderer: str = "auto",
    frames: int = 2,
    tilt_fraction: float = 0.25,
    realism: Any = "ideal",
) -> Shot:
    """Render ``frames`` frames of ``scenario`` with the simulator (``sim``) or the analytic
    renderer (``analytic``); ``auto`` takes the simulator when available. The analytic
    renderer tilts ``tilt_fraction`` of the rings lying on the base. ``realism`` is the
    simulator's error model (:func:`autosurg.sim.realism.load_realism`); when it hides the
    camera's pose, the camera is first calibrated hand-eye in that world."""
    if renderer == "auto":
        renderer = "sim" if sim_available() else "analytic"
    if renderer == "sim":
        return _render_sim(scenario, seed, frames, realism)
    return _render_analytic(scenario, seed, frames, tilt_fraction)


def _render_sim(scenario: Scenario, seed: int, frames: int, realism: Any = "ideal") -> Shot:
    from autosurg.bench.handeye_sim import calibrate_in_place, calibration_summary
    from autosurg.sim.realism import load_realism
    from autosurg.sim.world import SimWorld

    profile = load_realism(realism)
    calibrate = not profile.is_ideal  # the camera's pose is known only through calibration
    world = SimWorld(scenario, seed=seed, realism=profile, calibration_target=calibrate)
    cam = world.camera(seed=seed)
    calibration = None
    if calibrate:
        cal = calibrate_in_place(world, cam, HAND_EYE_POSES, seed)
        calibration = calibration_summary(cal, world.layout.T_world_camera)
    world.settle()
    clouds, images = [], []
    for _ in range(50 * frames):  # a dropped frame is retried; budget of 50 tries per frame
        frame = cam.capture()
        if frame is not None:
            clouds.append(cam.point_cloud(frame))
            images.append(CameraImage(frame.rgb, frame.depth, cam.intrinsics.matrix(), np.array(cam.T_world_camera)))
        if len(clouds) == frames:
            break
    truth, missing = {}, []
    for c in RING_COLOURS:
        if world.ring_in_view(c):
            T = world.ring_transform(c)
            truth[c] = (T[:3, 3].copy(), T[:3, 2].copy())
        else:
            missing.append(c)
    cam.close()
    return Shot(
        "sim",
        clouds,
        np.array(cam.T_world_camera),
        truth,
        dict(scenario.pegs),
        missing,
        profile.name,
        calibration,
        images,
    )


def _render_analytic(scenario: Scenario, seed: int, frames: int, tilt_fraction: float = 0.25) -> Shot:
    rng = np.random.default_rng(seed)
    scene = SyntheticScene.from_scenario(scenario, rng)
    for ring in scene.rings:  # a quarter of the rings on the base lean (10-30 deg), as against a peg or another ring
        on_base = scenario.rings[ring.colour].base is not None
        if on_base and tilt_fraction > 0 and rng.uniform() < tilt_fraction:
            tilt, az = np.radians(rng.uniform(10.0, 30.0)), rng.uniform(0, 2 * np.pi)
            ring.normal = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
            ring.centre = np.array(
                [ring.centre[0], ring.centre[1], RING_MAJOR_RADIUS * np.sin(tilt) + RING_TUBE_RADIUS]
            )
    cam = SyntheticCamera(scene, seed=seed)
    clouds = [cam.point_cloud(cam.capture()) for _ in range(frames)]
    truth = {
        ring.colour: (np.array(ring.centre), np.array(ring.normal) / np.linalg.norm(ring.normal))
        for ring in scene.rings
    }
    return Shot(
        "analytic", clouds, cam.T_world_camera, truth, dict(scenario.pegs), [c for c in RING_COLOURS if c not in truth]
    )


def random_scenario(rng: np.random.Generator, index: int) -> Scenario:
    """A random valid scenario: each ring on the base (55 %), on a free peg (30 %) or hidden
    (15 %); positions drawn until the scenario validates (budget 200 draws)."""
    half = np.array(BOARD_SIZE) / 2 - (RING_MAJOR_RADIUS + RING_TUBE_RADIUS + 0.004)
    for _ in range(200):
        free = list(DEFAULT_PEGS)
        rings: dict[str, Any] = {}
        for colour in RING_COLOURS:
            u = rng.uniform()
            if u < 0.55:
                x, y = rng.uniform(-half, half)
                rings[colour] = {"base": [float(round(x, 4)), float(round(y, 4))]}
            elif u < 0.85:
                rings[colour] = {"peg": free.pop(int(rng.integers(len(free))))}
            else:
                rings[colour] = "hidden"
        try:
            return parse_scenario(
                yaml.safe_dump({"name": f"random{index}", "rings": rings}), source=f"random scene {index}"
            )
        except Exception:  # noqa: BLE001 - an invalid draw is simply drawn again
            continue
    raise RuntimeError("no valid random scenario in 200 draws")


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(float(a @ b)), 0.0, 1.0))))


def frame_row(scenes: int, renderer: str, console: Any = None) -> dict[str, Any]:
    """Accuracy and timing over ``scenes`` random scenes (see the module docstring)."""
    rng = np.random.default_rng(SEED)
    first, per_frame, centre_err, normal_err = [], [], [], []
    in_view = found = false_pos = not_in_view = 0
    used = ""
    for i in range(scenes):
        shot = render(random_scenario(rng, i), seed=SEED + i, renderer=renderer, frames=2)
        used = shot.renderer
        vision = Vision(seed=SEED + i, viewpoint=shot.T_world_camera[:3, 3], expected_pegs=shot.pegs)
        t0 = time.perf_counter()
        vision.process(*shot.clouds[0])
        first.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        res = vision.process(*shot.clouds[-1])
        per_frame.append(time.perf_counter() - t0)
        for colour, (centre, normal) in shot.truth.items():
            in_view += 1
            obs = res.rings[colour]
            if obs.retrieved and obs.centre is not None and obs.normal is not None:
                found += 1
                centre_err.append(float(np.linalg.norm(obs.centre - centre)) * 1e3)
                normal_err.append(_angle_deg(obs.normal, normal))
        for colour in shot.not_in_view:
            not_in_view += 1
            false_pos += int(res.rings[colour].retrieved)
        if console is not None and (i + 1) % 10 == 0:
            console.print(f"  vision: {i + 1}/{scenes} scenes ({used})")
    return {
        "name": "frame_640x480",
        "median_s": statistics.median(per_frame),
        "runs": len(per_frame),
        "first_frame_median_s": statistics.median(first),
        "centre_error_mm": statistics.median(centre_err) if centre_err else float("nan"),
        "centre_error_p95_mm": float(np.percentile(centre_err, 95)) if centre_err else float("nan"),
        "normal_error_deg": statistics.median(normal_err) if normal_err else float("nan"),
        "detection_rate": found / in_view if in_view else float("nan"),
        "false_detection_rate": false_pos / not_in_view if not_in_view else 0.0,
        "rings_in_view": in_view,
        "scenes": scenes,
        "renderer": used,
    }


def hand_eye_sim_row(runs: int = HAND_EYE_RUNS, poses: int = HAND_EYE_POSES, console: Any = None) -> dict[str, Any]:
    """Hand-eye calibration in the MuJoCo scene over ``runs`` seeded runs of ``poses`` views."""
    from autosurg.bench.handeye_sim import SIM_TARGET, run_sim_calibration, score
    from autosurg.perception.handeye import calibrate_from_views
    from autosurg.sim.camera import NO_NOISE

    trans, rots, board, ideal, kin, kin_board, solve, wall, used, visited, rms = ([] for _ in range(11))
    for k in range(runs):
        seed = SEED + 2000 + k
        res = run_sim_calibration(poses, seed)
        trans.append(res.translation_error_mm)
        rots.append(res.rotation_error_deg)
        board.append(res.mean_error_mm)
        solve.append(res.solve_s)
        wall.append(res.wall_time_s)
        used.append(res.result.poses)
        visited.append(res.poses_commanded)
        rms.append(res.result.rms * 1e3)
        ideal.append(run_sim_calibration(poses, seed, noise=NO_NOISE).translation_error_mm)
        # the noisy-camera views again, the arm now reporting its tool position with 0.5 mm error per axis
        rng = np.random.default_rng(seed + 7)
        perturbed = []
        for T, frame in res.views:
            T = T.copy()
            T[:3, 3] += rng.normal(0.0, KINEMATIC_NOISE, 3)
            perturbed.append((T, frame))
        kin_score = score(calibrate_from_views(perturbed, res.intrinsics, SIM_TARGET), res.T_world_camera_true)
        kin.append(kin_score[1])
        kin_board.append(kin_score[0])
        if console is not None:
            console.print(
                f"  hand-eye (MuJoCo): {k + 1}/{runs} runs, {res.translation_error_mm:.3f} mm, {res.rotation_error_deg:.4f} deg"
            )
    return {
        "name": "hand_eye",
        "median_s": statistics.median(solve),
        "runs": runs,
        "calibration_error_mm": statistics.median(trans),
        "calibration_error_max_mm": max(trans),
        "rotation_error_deg": statistics.median(rots),
        "board_point_error_mm": statistics.median(board),
        "calibration_error_ideal_camera_mm": statistics.median(ideal),
        "calibration_error_kinematic_noise_mm": statistics.median(kin),
        "board_point_error_kinematic_noise_mm": statistics.median(kin_board),
        "kinematic_noise_mm": KINEMATIC_NOISE * 1e3,
        "residual_rms_mm": statistics.median(rms),
        "poses": int(statistics.median(used)),
        "poses_visited": int(max(visited)),
        "run_wall_median_s": statistics.median(wall),
        "target_mm": 1.0,
        "renderer": "sim (MuJoCo target on PSM1, D435 noise)",
    }


def hand_eye_row(runs: int, renderer: str) -> dict[str, Any]:
    """Secondary row ``hand_eye_analytic``: the analytic ray-cast target (not the MuJoCo
    scene) at 12 random tool poses, over ``runs`` calibrations."""
    from scipy.spatial.transform import Rotation

    if renderer == "auto":
        renderer = "sim" if sim_available() else "analytic"
    T_true, intr = DEFAULT_T_WORLD_CAMERA, D435_640x480
    if renderer == "sim":
        from autosurg.sim.world import SimWorld
        from autosurg.world import load_scenario

        cam = SimWorld(load_scenario("a")).camera()
        T_true, intr = np.array(cam.T_world_camera), cam.intrinsics
    board = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 11), np.linspace(-0.07, 0.07, 8), [0.0]), -1).reshape(-1, 3)
    errs, trans, rots, times, noisy = [], [], [], [], []
    for k in range(runs):
        rng = np.random.default_rng(SEED + 1000 + k)
        Y = np.eye(4)
        Y[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.2).as_matrix()
        Y[:3, 3] = [0.0, 0.0, -0.012] + rng.normal(0, 0.002, 3)
        A, B, C = simulate_hand_eye(T_true, intr, Y, random_tool_poses(rng, 12), seed=SEED + k)
        t0 = time.perf_counter()
        res = calibrate_hand_eye(A, B, C)
        times.append(time.perf_counter() - t0)
        e, t, r = pose_error(res.T_world_camera, T_true, board)
        errs.append(e)
        trans.append(t)
        rots.append(r)
        # the same run with the arm reporting its tool position with 0.5 mm (1 sigma) error per axis
        A, B, C = simulate_hand_eye(
            T_true,
            intr,
            Y,
            random_tool_poses(np.random.default_rng(SEED + 1000 + k), 12),
            seed=SEED + k,
            kinematic_noise=KINEMATIC_NOISE,
        )
        noisy.append(pose_error(calibrate_hand_eye(A, B, C).T_world_camera, T_true, board))
    return {
        "name": "hand_eye_analytic",
        "median_s": statistics.median(times),
        "runs": runs,
        "calibration_error_mm": statistics.median(trans),
        "rotation_error_deg": statistics.median(rots),
        "board_point_error_mm": statistics.median(errs),
        "calibration_error_kinematic_noise_mm": statistics.median([n[1] for n in noisy]),
        "board_point_error_kinematic_noise_mm": statistics.median([n[0] for n in noisy]),
        "kinematic_noise_mm": KINEMATIC_NOISE * 1e3,
        "poses": 12,
        "renderer": "analytic (ray-cast target, not the MuJoCo scene)",
    }


def run(repeat: int | None, console: Any) -> list[dict[str, Any]]:
    """Rows ``frame_640x480``, ``hand_eye`` and ``calibration/<profile>`` (MuJoCo; when the
    simulator is installed) and ``hand_eye_analytic``; ``repeat`` sets the number of scenes
    (>= 50 by default)."""
    scenes = max(repeat or SCENES, 1)
    rows = [frame_row(scenes, "auto", console)]
    if sim_available():
        from autosurg.bench.calibration import calibration_rows

        rows.append(hand_eye_sim_row(console=console))
        rows += calibration_rows(console=console)
    rows.append(hand_eye_row(5, "auto"))
    return rows
