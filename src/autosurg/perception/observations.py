"""What the vision pipeline reports: per-frame status, ring and peg observations.

All positions and directions are in the ``world`` frame (the frame of the point cloud the
camera delivers), metres. A ring that is not seen is an observation with
``retrieved = False`` and a reason: information for situation awareness, never an
exception. A frame that cannot be used (empty, non-finite, no board, absurd size) gives a
:class:`VisionResult` whose ``status`` says why and whose rings are all not retrieved, so
no stale pose is ever presented as current.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Frame statuses. ``ok`` is the only one for which ring poses are reported.
STATUS_OK = "ok"
STATUS_EMPTY = "empty"  # no points at all
STATUS_NON_FINITE = "non_finite"  # too many NaN/inf points to trust the frame
STATUS_BAD_SHAPE = "bad_shape"  # arrays of the wrong shape or dtype
STATUS_TOO_LARGE = "too_large"  # more points than any supported camera delivers
STATUS_OUT_OF_RANGE = "out_of_range"  # coordinates or colours outside any plausible range
STATUS_NO_BOARD = "no_board"  # no base plane where the board should be
STATUSES: tuple[str, ...] = (
    STATUS_OK,
    STATUS_EMPTY,
    STATUS_NON_FINITE,
    STATUS_BAD_SHAPE,
    STATUS_TOO_LARGE,
    STATUS_OUT_OF_RANGE,
    STATUS_NO_BOARD,
)


@dataclass(frozen=True)
class BasePlane:
    """The board's top plane ``normal . x + offset = 0`` (world frame), normal pointing up.

    Attributes
    ----------
    normal : array, shape (3,), unit
    offset : float, metres
    inliers : int, points supporting the plane
    rms : float, metres, RMS point-to-plane distance of the inliers
    """

    normal: np.ndarray
    offset: float
    inliers: int
    rms: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed height of ``points`` (N, 3) above the plane, shape (N,), metres."""
        return points @ self.normal + self.offset


@dataclass(frozen=True)
class PegObservation:
    """A static peg found on the first frame.

    Attributes
    ----------
    name : peg name (``red`` .. ``yellow``, ``grey1`` .. ``grey4``)
    colour : colour class seen (``grey`` for the grey pegs)
    position : array, shape (3,), foot of the peg axis on the base plane, metres
    axis : array, shape (3,), unit, the base-plane normal (pegs stand orthogonal to the base)
    height : float, metres, highest peg point above the base plane
    n_points : int, points of the peg after subsampling
    rms : float, metres, RMS of the known-radius cylinder fit
    source : ``depth`` (a cluster of the cloud) or ``colour`` (its silhouette in the colour
        image, where the depth has no return on it; then ``n_points`` counts pixels and
        ``height`` is the known peg height)
    """

    name: str
    colour: str
    position: np.ndarray
    axis: np.ndarray
    height: float
    n_points: int
    rms: float
    source: str = "depth"

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "colour": self.colour,
            "position": _list(self.position),
            "axis": _list(self.axis),
            "height": self.height,
            "n_points": self.n_points,
            "rms_mm": self.rms * 1e3,
            "source": self.source,
        }


@dataclass(frozen=True)
class RingObservation:
    """One ring colour in one frame.

    Attributes
    ----------
    colour : ring colour
    retrieved : True when the ring was found in this frame
    centre : array, shape (3,), torus centre, metres (None when not retrieved)
    normal : array, shape (3,), unit ring-plane normal oriented towards the camera side
        of the board (world ``+z`` hemisphere for a camera above the board); None when not retrieved
    rms : float, metres, RMS torus distance of the inliers (fit quality)
    inlier_fraction : float in [0, 1], inliers over cluster points
    coverage : float in [0, 1], fraction of 12 angular sectors around the ring holding inliers
    n_points : int, inlier points
    points : array, shape (K, 3), the ring's inlier points (world frame)
    reason : why it was not retrieved (empty when retrieved)
    timestamp : float, time of the frame the observation comes from
    """

    colour: str
    retrieved: bool
    centre: np.ndarray | None = None
    normal: np.ndarray | None = None
    rms: float = float("nan")
    inlier_fraction: float = 0.0
    coverage: float = 0.0
    n_points: int = 0
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    reason: str = ""
    timestamp: float = float("nan")

    @property
    def status(self) -> str:
        return "retrieved" if self.retrieved else "not retrieved"

    def to_dict(self, with_points: bool = False) -> dict[str, Any]:
        d: dict[str, Any] = {"colour": self.colour, "status": self.status}
        if self.retrieved:
            d.update(
                centre=_list(self.centre),
                normal=_list(self.normal),
                rms_mm=self.rms * 1e3,
                inlier_fraction=self.inlier_fraction,
                coverage=self.coverage,
                n_points=self.n_points,
            )
            if with_points:
                d["points"] = self.points.tolist()
        else:
            d["reason"] = self.reason
        return d


@dataclass(frozen=True)
class VisionResult:
    """Everything the pipeline found in one frame.

    Attributes
    ----------
    status : one of :data:`STATUSES`
    message : one sentence explaining a status other than ``ok`` (empty otherwise)
    rings : dict colour -> RingObservation, one per ring colour, always complete
    pegs : dict peg name -> PegObservation (the static pegs, empty until found)
    plane : the base plane, None until found
    timestamp : float
    n_points : int, points received; n_used : points after validation and subsampling
    dropped_non_finite : int, NaN/inf points removed before processing
    """

    status: str
    message: str
    rings: dict[str, RingObservation]
    pegs: dict[str, PegObservation]
    plane: BasePlane | None
    timestamp: float
    n_points: int = 0
    n_used: int = 0
    dropped_non_finite: int = 0

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OK

    def retrieved(self) -> list[str]:
        """Ring colours retrieved in this frame."""
        return [c for c, r in self.rings.items() if r.retrieved]

    def to_dict(self, with_points: bool = False) -> dict[str, Any]:
        return {
            "status": self.status,
            "message": self.message,
            "timestamp": self.timestamp,
            "n_points": self.n_points,
            "n_used": self.n_used,
            "dropped_non_finite": self.dropped_non_finite,
            "plane": None
            if self.plane is None
            else {
                "normal": _list(self.plane.normal),
                "offset": self.plane.offset,
                "rms_mm": self.plane.rms * 1e3,
            },
            "pegs": {n: p.to_dict() for n, p in self.pegs.items()},
            "rings": {c: r.to_dict(with_points) for c, r in self.rings.items()},
        }


def _list(a: np.ndarray | None) -> list[float] | None:
    return None if a is None else [float(x) for x in a]
