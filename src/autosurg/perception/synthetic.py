"""An analytic RGB-D renderer for tests, benchmarks and the CLI when no simulator camera exists.

This is NOT the MuJoCo simulator: it ray-casts (Open3D ``RaycastingScene``) finely
tessellated primitives -- the board (a box), pegs (cylinders), rings (tori), spheres -- seen
by a pinhole camera with the D435's colour intrinsics (:data:`autosurg.interfaces.D435`, the
specification the simulator's camera uses too), so occlusion and self-occlusion are real
(only the visible upper half of a ring tube returns points). Depth noise is Gaussian along the optical axis with a
standard deviation growing with the square of depth, as for a stereo camera:
``sigma(z) = depth_noise * (z / 0.2 m)^2`` (0.2 mm at 0.2 m by default, about what a
D435 gives at its shortest range); returns nearer than 0.105 m (the D435 minimum) are
dropped. Colours are Lambertian under a light at the camera plus ambient, with Gaussian
pixel noise. It implements :class:`autosurg.interfaces.DepthCamera`.

Ground truth is exact: ring centres and normals are the ones the scene was built from.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

from autosurg.interfaces import D435, CameraIntrinsics, RGBDFrame, look_at
from autosurg.world import COLOUR_RGB, Scenario
from autosurg.world.scene import BOARD_SIZE, PEG_HEIGHT, PEG_RADIUS, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .torus import orthonormal_pair

#: Board colour of the analytic scene (a neutral light grey-beige, unsaturated).
BOARD_RGB = (0.78, 0.74, 0.68)
#: The D435's colour stream (640x480, 615 px), the one camera specification of the code base
#: (:data:`autosurg.interfaces.D435`); depth is rendered aligned to it.
D435_640x480 = D435.colour
#: Nearest return (m): the paper's D435 minimum depth (this renderer has no stereo model).
MIN_DEPTH = 0.105


@dataclass
class Ring:
    """A ring of the analytic scene: colour, centre (3,), unit normal (3,), world frame."""

    colour: str
    centre: np.ndarray
    normal: np.ndarray


@dataclass
class Sphere:
    """A sphere of the analytic scene (used for the hand-eye calibration target)."""

    centre: np.ndarray
    radius: float
    rgb: tuple[float, float, float]


@dataclass
class SyntheticScene:
    """Board, pegs (name -> (x, y)), rings and spheres, world frame, metres."""

    pegs: dict[str, tuple[float, float]] = field(default_factory=dict)
    rings: list[Ring] = field(default_factory=list)
    spheres: list[Sphere] = field(default_factory=list)
    board: bool = True

    @classmethod
    def from_scenario(cls, scenario: Scenario, rng: np.random.Generator | None = None) -> SyntheticScene:
        """The scenario's initial state: rings on the base lie flat; a ring on a peg lies on
        the board around it (off-centre by up to 2 mm, drawn from ``rng`` when given); a ring
        in a hand is placed 1 cm below that arm's home, tilted 30 deg (no gripper is drawn);
        hidden rings are left out."""
        rings = []
        r = RING_TUBE_RADIUS
        for colour, st in scenario.rings.items():
            if st.hidden:
                continue
            if st.hand is not None:
                home = np.array(scenario.homes[st.hand], dtype=float)
                tilt = np.radians(30.0)
                rings.append(Ring(colour, home - np.array([0, 0, 0.01]), np.array([np.sin(tilt), 0.0, np.cos(tilt)])))
                continue
            xy = scenario.ring_position(colour)
            if xy is None:  # only hidden and held rings have none, both handled above
                continue
            x, y = xy
            if st.peg is not None and rng is not None:
                a, d = rng.uniform(0, 2 * np.pi), rng.uniform(0, 0.002)
                x, y = x + d * np.cos(a), y + d * np.sin(a)
            rings.append(Ring(colour, np.array([x, y, r]), np.array([0.0, 0.0, 1.0])))
        return cls(dict(scenario.pegs), rings)

    def peg_colour(self, name: str) -> tuple[float, float, float]:
        return COLOUR_RGB["grey" if name.startswith("grey") else name]


#: Default camera: 0.19 m above the board, 0.09 m towards -y, looking at the board centre.
DEFAULT_T_WORLD_CAMERA = look_at(np.array([0.0, -0.09, 0.19]), np.zeros(3))
DEFAULT_T_WORLD_CAMERA.flags.writeable = False  # a shared default: callers copy it


class SyntheticCamera:
    """Ray-cast RGB-D camera on a :class:`SyntheticScene` (implements ``DepthCamera``).

    Parameters
    ----------
    scene : SyntheticScene
    intrinsics : CameraIntrinsics (default the D435's colour stream, 640x480 at 615 px)
    T_world_camera : (4, 4), optical frame (z forward, x right, y down)
    depth_noise : metres, standard deviation at 0.2 m depth (scales with depth squared)
    colour_noise : standard deviation of RGB noise in [0, 1] units
    seed : seeds the noise
    """

    def __init__(
        self,
        scene: SyntheticScene,
        intrinsics: CameraIntrinsics = D435_640x480,
        T_world_camera: np.ndarray = DEFAULT_T_WORLD_CAMERA,
        *,
        depth_noise: float = 0.0002,
        colour_noise: float = 0.02,
        seed: int = 0,
    ) -> None:
        self.intrinsics = intrinsics
        self.T_world_camera = np.array(T_world_camera, dtype=float)
        self.depth_noise = float(depth_noise)
        self.colour_noise = float(colour_noise)
        self.rng = np.random.default_rng(seed)
        self._time = 0.0
        self.set_scene(scene)
        K = intrinsics
        u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
        # per-pixel ray in the camera frame with unit z, so a point is depth * ray
        self._rays_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, dtype=float)], axis=-1)

    def set_scene(self, scene: SyntheticScene) -> None:
        """Replace the scene (rebuilds the ray-casting structure)."""
        self.scene = scene
        self._rc = o3d.t.geometry.RaycastingScene()
        self._colours: list[tuple[float, float, float]] = []
        for mesh, rgb in _meshes(scene):
            self._rc.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
            self._colours.append(rgb)

    def capture(self) -> RGBDFrame:
        """Render one frame (depth in metres along the optical axis, 0 where no return)."""
        K = self.intrinsics
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        dirs = self._rays_cam.reshape(-1, 3) @ R.T
        rays = np.hstack([np.broadcast_to(t, dirs.shape), dirs]).astype(np.float32)
        ans = self._rc.cast_rays(o3d.core.Tensor(rays, dtype=o3d.core.float32, device=o3d.core.Device("CPU:0")))
        depth = ans["t_hit"].numpy().astype(np.float64)  # unit-z rays: t is the depth
        hit = np.isfinite(depth)
        ids = ans["geometry_ids"].numpy()
        normals = ans["primitive_normals"].numpy()
        base = np.zeros((len(depth), 3))
        palette = np.array(self._colours) if self._colours else np.zeros((1, 3))
        base[hit] = palette[ids[hit]]
        unit = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        lambert = np.abs(np.einsum("ij,ij->i", normals, unit))
        rgb = base * (0.35 + 0.65 * lambert)[:, None]
        rgb += self.rng.normal(0.0, self.colour_noise, rgb.shape)
        sigma = self.depth_noise * (depth / 0.2) ** 2
        depth = np.where(hit, depth + self.rng.normal(0.0, 1.0, depth.shape) * np.where(hit, sigma, 0.0), 0.0)
        depth[depth < MIN_DEPTH] = 0.0
        rgb[depth == 0.0] = 0.0
        self._time += 1.0 / 30.0
        return RGBDFrame(
            rgb=(np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8).reshape(K.height, K.width, 3),
            depth=depth.astype(np.float32).reshape(K.height, K.width),
            timestamp=self._time,
        )

    def camera_points(self, frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray]:
        """Points (N, 3) in the camera frame and colours (N, 3) in [0, 1] of the pixels with depth."""
        d = frame.depth.reshape(-1)
        valid = d > 0
        pts = self._rays_cam.reshape(-1, 3)[valid] * d[valid, None]
        return pts, frame.rgb.reshape(-1, 3)[valid].astype(np.float32) / 255.0

    def point_cloud(self, frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray]:
        """Points (N, 3) in the world frame and colours (N, 3) in [0, 1] (pixels without depth left out)."""
        pts, cols = self.camera_points(frame)
        return pts @ self.T_world_camera[:3, :3].T + self.T_world_camera[:3, 3], cols


def _meshes(scene: SyntheticScene) -> Iterator[tuple[o3d.geometry.TriangleMesh, tuple[float, float, float]]]:
    if scene.board:
        bx, by = BOARD_SIZE
        box = o3d.geometry.TriangleMesh.create_box(bx, by, 0.01)
        box.translate((-bx / 2, -by / 2, -0.01))
        yield box, BOARD_RGB
    for name, (x, y) in scene.pegs.items():
        cyl = o3d.geometry.TriangleMesh.create_cylinder(PEG_RADIUS, PEG_HEIGHT, resolution=48, split=1)
        cyl.translate((x, y, PEG_HEIGHT / 2))
        yield cyl, scene.peg_colour(name)
    for ring in scene.rings:
        tor = o3d.geometry.TriangleMesh.create_torus(
            RING_MAJOR_RADIUS, RING_TUBE_RADIUS, radial_resolution=120, tubular_resolution=36
        )
        n = np.asarray(ring.normal, float) / np.linalg.norm(ring.normal)
        t1, t2 = orthonormal_pair(n)
        tor.rotate(np.stack([t1, t2, n], axis=1), center=(0, 0, 0))
        tor.translate(ring.centre)
        yield tor, COLOUR_RGB[ring.colour]
    for s in scene.spheres:
        sph = o3d.geometry.TriangleMesh.create_sphere(s.radius, resolution=40)
        sph.translate(s.centre)
        yield sph, s.rgb


# ---------------------------------------------------------------------------- hand-eye in simulation
def random_tool_poses(
    rng: np.random.Generator,
    count: int,
    *,
    centre: tuple[float, float, float] = (0.0, 0.0, 0.05),
    extent: tuple[float, float, float] = (0.05, 0.04, 0.02),
    max_tilt_deg: float = 30.0,
) -> list[np.ndarray]:
    """``count`` tool poses ``T_world_tool`` (4, 4) above the board: tool z pointing down,
    tilted up to ``max_tilt_deg`` and rolled freely (rotations about varied axes, as the
    hand-eye problem needs)."""
    from scipy.spatial.transform import Rotation

    poses = []
    down = Rotation.from_euler("x", 180.0, degrees=True)
    for _ in range(count):
        axis = rng.normal(size=3)
        axis[2] = 0.0
        axis /= np.linalg.norm(axis)
        tilt = Rotation.from_rotvec(axis * np.radians(rng.uniform(5.0, max_tilt_deg)))
        roll = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi))
        T = np.eye(4)
        T[:3, :3] = (tilt * down * roll).as_matrix()
        T[:3, 3] = np.asarray(centre) + rng.uniform(-1.0, 1.0, 3) * np.asarray(extent)
        poses.append(T)
    return poses


def simulate_hand_eye(
    T_world_camera: np.ndarray,
    intrinsics: CameraIntrinsics,
    T_tool_target: np.ndarray,
    T_world_tool: list[np.ndarray],
    *,
    seed: int,
    depth_noise: float = 0.0002,
    kinematic_noise: float = 0.0,
) -> tuple[list[np.ndarray], list[np.ndarray], list[dict[str, np.ndarray]]]:
    """Render the sphere target at each tool pose and measure it, as a calibration run would.

    Parameters
    ----------
    T_world_camera : (4, 4) the true camera pose (ground truth; never given to the solver)
    T_tool_target : (4, 4) the true target mounting on the tool
    T_world_tool : tool poses (4, 4) the arm is commanded to
    kinematic_noise : metres, Gaussian error added to the tool positions the arm reports

    Returns
    -------
    reported tool poses, measured ``T_camera_target`` and sphere centres (camera frame) of
    the poses where the target was seen (at least three spheres).
    """
    from .handeye import TARGET_SPHERE_RADIUS, TARGET_SPHERES, target_centres, target_pose

    rng = np.random.default_rng(seed)
    cam = SyntheticCamera(SyntheticScene(board=False), intrinsics, T_world_camera, depth_noise=depth_noise, seed=seed)
    tools, targets, centres = [], [], []
    for T in T_world_tool:
        Tt = T @ T_tool_target
        spheres = [
            Sphere(Tt[:3, :3] @ np.array(p) + Tt[:3, 3], TARGET_SPHERE_RADIUS, COLOUR_RGB[c])
            for c, p in TARGET_SPHERES.items()
        ]
        cam.set_scene(SyntheticScene(spheres=spheres, board=True))
        pts, cols = cam.camera_points(cam.capture())
        seen = target_centres(pts, cols)
        pose = target_pose(seen)
        if pose is None:
            continue
        reported = T.copy()
        reported[:3, 3] += rng.normal(0.0, kinematic_noise, 3)
        tools.append(reported)
        targets.append(pose)
        centres.append(seen)
    return tools, targets, centres
