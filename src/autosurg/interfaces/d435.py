"""The Intel RealSense D435: the one camera specification of the code base, and camera placement.

Both the MuJoCo camera (:mod:`autosurg.sim.camera`) and the analytic ray-cast camera
(:mod:`autosurg.perception.synthetic`) take their intrinsics from :data:`D435`, and both
place a camera with :func:`look_at`.

Streams (values and their sources):

* colour, 640x480: fx = fy = 615 px, principal point at the image centre (pixel centres at
  integer coordinates). A 4:3 crop of the colour imager (69 x 42 deg at 16:9); D435 units
  report fx 610-617 px at 640x480 (librealsense ``rs-enumerate-devices`` dumps, e.g.
  realsense-ros #2788, librealsense #7300). This is the image perception works in: depth is
  registered (aligned) to it, as the SDK's ``align`` to colour does.
* depth, 848x480 (Intel's optimal D435 depth resolution, "Tuning depth cameras for best
  performance", Grunnet-Jepsen et al.): f = 0.5 * 848 / tan(HFOV / 2) with HFOV about
  90 deg (Intel's subpixel-linearity white paper), 427 px as measured units report
  (DESIGN.md). The depth frame is the left imager's; the right imager sits ``baseline`` =
  50 mm along +x.
* depth to colour: the colour camera's optical centre is 14.6 mm along -x of the depth origin
  (``T_colour_depth`` translation +14.6 mm in x; factory extrinsics of D435 units, e.g.
  appliedAI-Initiative/orb_slam_2_ros #46: (14.6, -0.1, 0.5) mm and < 0.4 deg). We keep the
  x offset and neglect the sub-millimetre y/z offsets and the rotation.
* depth range: the D4 ASIC searches ``max_disparity_px`` = 126 disparities, so the nearest
  measurable depth is ``MinZ = f * baseline / 126`` = 0.169 m at 848x480 (Intel tuning white
  paper); the far limit (3 m) is our choice, far beyond the scene. A *disparity shift* ``s``
  (an advanced-mode setting Intel recommends for close range) searches disparities
  ``s .. s + 126`` instead: ``MinZ = f B / (s + 126)``, ``MaxZ = f B / s``
  (:meth:`D435Spec.depth_range`).
* depth noise: RMS = Z^2 * subpixel / (f * baseline) (Intel tuning white paper), subpixel
  about 0.08 for a well-textured scene (0.05 at best, above 0.2 the unit needs recalibrating).

Frames: ``T_world_camera`` maps the OpenCV optical frame (x right, y down, z forward) to the
world. ``T_colour_depth`` maps depth-frame coordinates to colour-frame coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from . import CameraIntrinsics


def _T_colour_depth() -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = 0.0146
    T.flags.writeable = False
    return T


@dataclass(frozen=True)
class D435Spec:
    """An Intel RealSense D435 (see the module docstring for every value's source).

    Attributes
    ----------
    colour : CameraIntrinsics, the colour stream (640 x 480) that perception sees
    depth : CameraIntrinsics, the depth stream (848 x 480), left-imager frame
    baseline : m, left to right imager, along +x of the depth frame
    T_colour_depth : array, shape (4, 4), depth-frame to colour-frame coordinates
    max_disparity_px : disparities searched by the stereo matcher
    subpixel : typical subpixel accuracy of the matcher (px)
    max_depth : m, far limit of the returns (our choice)
    """

    colour: CameraIntrinsics = CameraIntrinsics(640, 480, 615.0, 615.0, 319.5, 239.5)
    depth: CameraIntrinsics = CameraIntrinsics(848, 480, 427.0, 427.0, 423.5, 239.5)
    baseline: float = 0.050
    T_colour_depth: np.ndarray = field(default_factory=_T_colour_depth)
    max_disparity_px: float = 126.0
    subpixel: float = 0.08
    max_depth: float = 3.0

    @property
    def min_depth(self) -> float:
        """Nearest measurable depth (m): f * baseline / max disparity (0.169 m)."""
        return self.depth.fx * self.baseline / self.max_disparity_px

    def depth_range(self, disparity_shift: float = 0.0) -> tuple[float, float]:
        """(MinZ, MaxZ) in m with a disparity shift (px): f B / (shift + 126), f B / shift
        (``max_depth`` without a shift)."""
        fb = self.depth.fx * self.baseline
        far = self.max_depth if disparity_shift <= 0 else min(self.max_depth, fb / disparity_shift)
        return fb / (disparity_shift + self.max_disparity_px), far

    def depth_rms(self, z: np.ndarray | float, subpixel: float | None = None) -> np.ndarray:
        """Intel's RMS depth error (m) at depth ``z`` (m): z^2 * subpixel / (f * baseline)."""
        s = self.subpixel if subpixel is None else subpixel
        return s * np.asarray(z, dtype=float) ** 2 / (self.depth.fx * self.baseline)


#: The D435 of the scene (the endoscope's camera).
D435 = D435Spec()


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_camera``, shape (4, 4), of an OpenCV optical frame (z forward, x right, y
    down) at ``eye`` (3,) looking at ``target`` (3,), with the image's "up" (-y) as close to
    ``up`` (3,) as possible (x = z cross up).

    Raises
    ------
    ValueError
        when ``eye`` and ``target`` coincide or ``up`` is parallel to the viewing direction.
    """
    eye_, target_ = np.asarray(eye, float), np.asarray(target, float)
    z = target_ - eye_
    if np.linalg.norm(z) < 1e-12:
        raise ValueError("Expected a target different from the eye position.")
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("Expected an up direction not parallel to the viewing direction.")
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = eye_
    return T


__all__ = ["D435", "D435Spec", "look_at"]
