"""The simulator's error model: what separates the simulated dVRK from an ideal one.

A :class:`RealismProfile` holds the *sizes* of the errors; :mod:`autosurg.sim.errors` draws
an episode's hidden values from them with the world's seed. Built-in profiles
(:data:`PROFILES`): ``ideal`` (the world as it was before the error model: exact kinematics
and camera pose, the old per-pixel camera noise, an instrument that collides with nothing),
``ideal-contact`` (ideal with the instrument's contact model: a staging profile), ``dvrk`` (a
calibrated lab set-up, the default of the CLI) and ``harsh`` (an uncalibrated one). :func:`load_realism` takes a
built-in name or a YAML file with the same fields (nested as in :func:`RealismProfile.to_dict`;
fields not given take the values of ``base``, default ``ideal``).

Every field carries its unit, allowed range and source in its metadata
(:func:`field_table` lists them; README "Simulator" prints that table). Sources:

* Seita et al., "Fast and reliable autonomous surgical debridement with cable-driven robots
  using a two-phase calibration procedure", ICRA 2018: cable-driven arms have
  direction-dependent error (hysteresis, cable stretch);
* Seita et al. / Berkeley peg transfer, ISMR 2020: dVRK tip error about 4-5 mm uncalibrated,
  1-2 mm after calibration;
* Hwang et al., "Efficiently calibrating cable-driven surgical robots with RGBD fiducial
  sensing and recurrent neural networks", RA-L 2020: mean tracking error 2.96 mm, 0.65 mm
  after an RGBD-fiducial-trained correction (peg transfer 39.4 % -> 96.7 %);
* the AMBF surgical robotics challenge: hidden constant joint offsets, up to a few degrees
  on joints 1-2 and millimetres on the insertion;
* Intel, "Tuning depth cameras for best performance" (Grunnet-Jepsen et al.): the D435's RMS
  depth error formula and subpixel values (the camera's specification is
  :data:`autosurg.interfaces.D435`);
* Ginesi et al., IROS 2020 (the paper): light conditions caused some of its vision errors;
* "our choice" where no source gives a number.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from autosurg.world import InputError

SOURCE_AMBF = "AMBF surgical robotics challenge: hidden constant joint offsets (degrees on joints 1-2, mm on insertion)"
SOURCE_TIP = "tip error of a dVRK: 4-5 mm uncalibrated, 1-2 mm calibrated (Seita et al. ISMR 2020); 2.96 mm, 0.65 mm after RGBD-fiducial correction (Hwang et al. RA-L 2020)"
SOURCE_CABLE = "cable stretch and hysteresis make the error direction-dependent (Seita et al. ICRA 2018, Hwang et al. RA-L 2020); width our choice"
SOURCE_INTEL = "Intel, Tuning depth cameras for best performance: RMS = Z^2 subpixel / (f B), subpixel ~0.08"
SOURCE_REAL_UNITS = "measured RMS of real D435 units is a few times Intel's formula (issue 12: about 2-3x at 0.5 m)"
SOURCE_LIGHT = (
    "the paper (Ginesi et al. IROS 2020) names light conditions as a cause of its vision errors; size our choice"
)
OURS = "our choice"


def _field(default: Any, lo: float | None, hi: float | None, unit: str, source: str, doc: str) -> Any:
    return field(default=default, metadata={"range": (lo, hi), "unit": unit, "source": source, "doc": doc})


@dataclass(frozen=True)
class KinematicErrors:
    """Hidden errors of each PSM's kinematics and readings (drawn per arm).

    The offsets' standard deviations set the *mix* of the error sources; when
    ``tip_error_mm`` is given, the drawn offsets are then scaled together so that the static
    tip error (true tip vs forward kinematics of the readings) lies in that range at every
    point of the task workspace (:func:`autosurg.sim.errors.workspace_poses`), with room left
    for the backlash.
    """

    tip_error_mm: tuple[float, float] | None = _field(
        None, 0.0, 20.0, "mm", SOURCE_TIP, "static tip error range over the workspace (null: offsets as drawn)"
    )
    outer_offset_deg: float = _field(0.0, 0.0, 10.0, "deg", SOURCE_AMBF, "sigma of the constant offsets of joints 1-2")
    insertion_offset_mm: float = _field(0.0, 0.0, 10.0, "mm", SOURCE_AMBF, "sigma of the constant insertion offset")
    wrist_offset_deg: float = _field(0.0, 0.0, 10.0, "deg", OURS, "sigma of the constant offsets of joints 4-6")
    rcm_offset_mm: float = _field(0.0, 0.0, 10.0, "mm", OURS, "sigma per axis of the remote centre's true position")
    encoder_noise_deg: float = _field(
        0.0, 0.0, 1.0, "deg", OURS, "sigma of each revolute joint reading (per control step)"
    )
    encoder_noise_mm: float = _field(0.0, 0.0, 1.0, "mm", OURS, "sigma of each insertion reading (per control step)")
    backlash_outer_deg: float = _field(0.0, 0.0, 2.0, "deg", SOURCE_CABLE, "width of the cable backlash of joints 1-2")
    backlash_insertion_mm: float = _field(
        0.0, 0.0, 2.0, "mm", SOURCE_CABLE, "width of the cable backlash of the insertion"
    )
    jaw_noise_deg: float = _field(0.0, 0.0, 5.0, "deg", OURS, "sigma of each jaw-angle reading")


@dataclass(frozen=True)
class CameraErrors:
    """The D435's depth and colour errors.

    ``model``: ``"direct"`` renders depth at the colour camera with independent per-pixel
    noise (the camera before the error model); ``"stereo"`` renders depth at the depth
    sensor (848x480, 427 px), adds disparity noise correlated over the matching window,
    the right imager's occlusion band, holes and flying pixels at depth edges and on thin
    objects, the minimum range, and registers it to the colour image
    (:mod:`autosurg.sim.stereo`).
    """

    model: str = _field("direct", None, None, "", OURS, "depth pipeline: direct or stereo")
    subpixel: float = _field(0.08, 0.0, 1.0, "px", SOURCE_INTEL, "subpixel accuracy in Intel's RMS formula")
    rms_factor: float = _field(1.0, 0.0, 10.0, "", SOURCE_REAL_UNITS, "depth RMS as a multiple of Intel's formula")
    correlation_px: int = _field(
        1, 1, 15, "px", OURS, "matching window over which depth noise is correlated (1: independent)"
    )
    min_depth_m: float | None = _field(
        0.105,
        0.0,
        1.0,
        "m",
        "the paper: D435 minimum depth 0.105 m; null: the D435's MinZ = f B / (shift + 126) (Intel tuning white paper)",
        "nearest return",
    )
    disparity_shift_px: float = _field(
        0.0,
        0.0,
        200.0,
        "px",
        "Intel tuning white paper: a disparity shift brings MinZ closer for close-range work (MaxZ = f B / shift); 60 is our choice for a board 0.2 m away",
        "stereo search starts at this disparity: range f B / (shift + 126) .. f B / shift",
    )
    dropout: float = _field(0.005, 0.0, 1.0, "", OURS, "probability that a pixel has no return")
    edge_jump_mm: float = _field(4.0, 0.1, 100.0, "mm", OURS, "depth jump between neighbours that counts as an edge")
    edge_hole_prob: float = _field(
        0.5,
        0.0,
        1.0,
        "",
        "stereo matching fails at occlusion boundaries; size our choice",
        "probability that an edge pixel has no return",
    )
    flying_pixel_prob: float = _field(
        0.0,
        0.0,
        1.0,
        "",
        "stereo 'flying pixels' between foreground and background; size our choice",
        "probability that an edge pixel returns a depth between its two sides",
    )
    thin_hole_prob: float = _field(
        0.0,
        0.0,
        1.0,
        "",
        "structures narrower than the matching window are lost; size our choice",
        "probability that a pixel of a structure narrower than the window has no return",
    )
    rgb_noise: float = _field(2.0, 0.0, 50.0, "levels", OURS, "sigma of the colour noise (0-255 levels)")
    white_balance: float = _field(
        0.0, 0.0, 0.5, "", SOURCE_LIGHT, "sigma of the per-episode gain of each colour channel"
    )
    brightness: float = _field(0.0, 0.0, 0.5, "", SOURCE_LIGHT, "sigma of the per-episode brightness gain")
    brightness_drift: float = _field(0.0, 0.0, 0.5, "", SOURCE_LIGHT, "amplitude of the slow brightness change")
    drift_period_s: float = _field(20.0, 0.1, 1000.0, "s", OURS, "period of the slow brightness change")


@dataclass(frozen=True)
class CalibrationErrors:
    """How far the camera's true pose is from where the set-up says it is (until a hand-eye
    calibration finds it, perception's ``T_world_camera`` is the nominal pose)."""

    camera_mount_mm: float = _field(0.0, 0.0, 50.0, "mm", OURS, "sigma per axis of the camera's true position offset")
    camera_mount_deg: float = _field(
        0.0, 0.0, 10.0, "deg", OURS, "sigma of the camera's true orientation offset (rotation-vector components)"
    )


@dataclass(frozen=True)
class ContactModel:
    """How the instrument meets the scene.

    ``model``: ``"bodies"`` — the jaws are boxes, the shaft, wrist and jaws collide with the
    pegs, rings and board, a grasp holds only when both jaws pinch the tube within the
    friction cone (:mod:`autosurg.sim.instrument`), the jaws open to 40 deg; ``"ghost"`` —
    the simulator before the error model: the instrument collides with nothing and a closing
    jaw holds a ring whose core circle is within 2.5 mm of the tool tip, in any orientation,
    the jaw stopping at 2 atan(r / jaw length), the jaws open to 60 deg. Pushes happen by
    contact with the pusher rod in both.
    """

    model: str = _field(
        "ghost",
        None,
        None,
        "",
        "ghost: the simulator before issue 12; bodies: our jaw and instrument model",
        "instrument contact model: ghost or bodies",
    )


@dataclass(frozen=True)
class RealismProfile:
    """Sizes of the simulator's errors (see the module docstring); validated on creation."""

    name: str = "ideal"
    description: str = ""
    kinematics: KinematicErrors = field(default_factory=KinematicErrors)
    camera: CameraErrors = field(default_factory=CameraErrors)
    calibration: CalibrationErrors = field(default_factory=CalibrationErrors)
    contact: ContactModel = field(default_factory=ContactModel)

    def __post_init__(self) -> None:
        _check(self, f"realism profile {self.name!r}")

    @property
    def is_ideal(self) -> bool:
        """No kinematic, reading or calibration error (the camera may still be noisy)."""
        k, c = self.kinematics, self.calibration
        return not any(getattr(k, f.name) for f in dataclasses.fields(k)) and not (
            c.camera_mount_mm or c.camera_mount_deg
        )

    def to_dict(self) -> dict[str, Any]:
        """The profile as plain data (the YAML format; tuples as lists)."""
        return _plain(dataclasses.asdict(self))


_SECTIONS: dict[str, type] = {
    "kinematics": KinematicErrors,
    "camera": CameraErrors,
    "calibration": CalibrationErrors,
    "contact": ContactModel,
}
_CHOICES = {"camera.model": ("direct", "stereo"), "contact.model": ("ghost", "bodies")}


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (tuple, list)):
        return [_plain(v) for v in x]
    return x


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_value(where: str, name: str, f: dataclasses.Field, v: Any) -> Any:
    """The value ``v`` of field ``f`` converted to its type; InputError naming it when wrong."""
    lo, hi = f.metadata["range"]
    label = f"{where}: field {name}"
    if name in _CHOICES:
        if v not in _CHOICES[name]:
            raise InputError(f"{label} must be one of {', '.join(_CHOICES[name])}, got {v!r}.")
        return v
    if name == "kinematics.tip_error_mm":
        if v is None:
            return None
        if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(_is_number(x) for x in v):
            raise InputError(f"{label} must be null or a pair [low, high] of numbers (mm), got {v!r}.")
        a, b = float(v[0]), float(v[1])
        if not (lo <= a <= b <= hi):
            raise InputError(f"{label} must satisfy {lo:g} <= low <= high <= {hi:g} mm, got [{a:g}, {b:g}].")
        return (a, b)
    if v is None and name == "camera.min_depth_m":
        return None
    if not _is_number(v):
        raise InputError(f"{label} must be a number, got {v!r}.")
    if f.type in ("int", int):
        if float(v) != int(v):
            raise InputError(f"{label} must be a whole number, got {v!r}.")
        v = int(v)
    else:
        v = float(v)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise InputError(
            f"{label} must be in [{lo:g}, {hi:g}]{' ' + f.metadata['unit'] if f.metadata['unit'] else ''}, got {v:g}."
        )
    return v


def _check(profile: RealismProfile, where: str) -> None:
    if not isinstance(profile.name, str) or not profile.name:
        raise InputError(f"{where}: field name must be a non-empty string, got {profile.name!r}.")
    for section, cls in _SECTIONS.items():
        obj = getattr(profile, section)
        if not isinstance(obj, cls):
            raise InputError(f"{where}: field {section} must be a {cls.__name__}, got {type(obj).__name__}.")
        for f in dataclasses.fields(cls):
            checked = _check_value(where, f"{section}.{f.name}", f, getattr(obj, f.name))
            object.__setattr__(obj, f.name, checked)


def _from_mapping(data: Any, where: str, default_name: str) -> RealismProfile:
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a mapping of profile fields, got {type(data).__name__}.")
    allowed = {"name", "description", "base", *_SECTIONS}
    unknown = sorted(set(map(str, data)) - allowed)
    if unknown:
        raise InputError(f"{where}: field {unknown[0]!r} is unknown; allowed: {', '.join(sorted(allowed))}.")
    base_name = data.get("base", "ideal")
    if base_name not in PROFILES:
        raise InputError(f"{where}: field base must be a built-in profile ({', '.join(PROFILES)}), got {base_name!r}.")
    base = PROFILES[base_name]
    sections = {}
    for section, cls in _SECTIONS.items():
        given = data.get(section, {})
        if given is None:
            given = {}
        if not isinstance(given, dict):
            raise InputError(f"{where}: field {section} must be a mapping of its fields, got {given!r}.")
        names = {f.name: f for f in dataclasses.fields(cls)}
        bad = sorted(set(map(str, given)) - set(names))
        if bad:
            raise InputError(f"{where}: field {section}.{bad[0]} is unknown; allowed: {', '.join(names)}.")
        values = {k: _check_value(where, f"{section}.{k}", names[k], v) for k, v in given.items()}
        sections[section] = dataclasses.replace(getattr(base, section), **values)
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise InputError(f"{where}: field name must be a non-empty string, got {name!r}.")
    description = data.get("description", f"{base.name} with the changes of {where}")
    if not isinstance(description, str):
        raise InputError(f"{where}: field description must be a string, got {description!r}.")
    return RealismProfile(name, description, **sections)


IDEAL = RealismProfile(
    "ideal",
    "the world before the error model: exact kinematics and readings, the true camera pose, "
    "depth rendered at the colour camera with independent per-pixel noise, an instrument that "
    "collides with nothing and grasps within 2.5 mm",
)

IDEAL_CONTACT = RealismProfile(
    "ideal-contact",
    "ideal, but the instrument is made of bodies: it collides with pegs, rings and board and "
    "grasps only by pinching the tube (a staging profile: contact without errors)",
    contact=ContactModel("bodies"),
)

DVRK = RealismProfile(
    "dvrk",
    "a calibrated lab dVRK: 1-3 mm tip error from hidden joint and remote-centre offsets, "
    "small cable backlash, a D435 with stereo depth noise 2x Intel's formula, mild lighting change, "
    "a camera pose known to ~5 mm / 1.5 deg until hand-eye calibration",
    KinematicErrors(
        tip_error_mm=(1.0, 3.0),
        outer_offset_deg=0.5,
        insertion_offset_mm=1.0,
        wrist_offset_deg=0.5,
        rcm_offset_mm=1.0,
        encoder_noise_deg=0.01,
        encoder_noise_mm=0.01,
        backlash_outer_deg=0.1,
        backlash_insertion_mm=0.1,
        jaw_noise_deg=0.5,
    ),
    CameraErrors(
        model="stereo",
        subpixel=0.08,
        rms_factor=2.0,
        correlation_px=5,
        min_depth_m=None,
        disparity_shift_px=60.0,
        dropout=0.005,
        edge_jump_mm=3.0,
        edge_hole_prob=0.3,
        flying_pixel_prob=0.15,
        thin_hole_prob=0.5,
        rgb_noise=3.0,
        white_balance=0.03,
        brightness=0.06,
        brightness_drift=0.05,
        drift_period_s=20.0,
    ),
    CalibrationErrors(camera_mount_mm=5.0, camera_mount_deg=1.5),
    ContactModel("bodies"),
)

HARSH = RealismProfile(
    "harsh",
    "an uncalibrated dVRK: 3-5 mm tip error, larger cable backlash and reading noise, depth noise 3x "
    "Intel's formula, strong lighting change, a camera pose known to ~10 mm / 3 deg",
    KinematicErrors(
        tip_error_mm=(3.0, 5.0),
        outer_offset_deg=1.5,
        insertion_offset_mm=2.0,
        wrist_offset_deg=1.0,
        rcm_offset_mm=2.5,
        encoder_noise_deg=0.03,
        encoder_noise_mm=0.03,
        backlash_outer_deg=0.2,
        backlash_insertion_mm=0.3,
        jaw_noise_deg=1.0,
    ),
    CameraErrors(
        model="stereo",
        subpixel=0.08,
        rms_factor=3.0,
        correlation_px=5,
        min_depth_m=None,
        disparity_shift_px=60.0,
        dropout=0.02,
        edge_jump_mm=3.0,
        edge_hole_prob=0.5,
        flying_pixel_prob=0.3,
        thin_hole_prob=0.8,
        rgb_noise=5.0,
        white_balance=0.08,
        brightness=0.15,
        brightness_drift=0.12,
        drift_period_s=15.0,
    ),
    CalibrationErrors(camera_mount_mm=10.0, camera_mount_deg=3.0),
    ContactModel("bodies"),
)

#: Built-in profiles by name.
PROFILES: dict[str, RealismProfile] = {p.name: p for p in (IDEAL, IDEAL_CONTACT, DVRK, HARSH)}


def load_realism(spec: str | Path | RealismProfile | None) -> RealismProfile:
    """A profile from a built-in name (``ideal``, ``dvrk``, ``harsh``), a YAML file path or a
    profile (returned as is); None gives ``ideal``.

    Raises
    ------
    InputError
        one sentence naming the file (or name) and the offending field.
    """
    if spec is None:
        return IDEAL
    if isinstance(spec, RealismProfile):
        return spec
    text = str(spec)
    if text in PROFILES:
        return PROFILES[text]
    path = Path(text)
    if path.suffix.lower() not in (".yaml", ".yml") and not path.exists():
        raise InputError(f"realism profile {text!r} is neither a built-in ({', '.join(PROFILES)}) nor a YAML file.")
    if not path.is_file():
        raise InputError(f"realism file {text}: does not exist or is not a file.")
    try:
        data = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"realism file {text}: is not valid YAML ({first}).") from None
    return _from_mapping(data, f"realism file {text}", path.stem)


#: Half-width (mm) of the tip-error range :func:`with_tip_error` asks for: with the joint and
#: remote-centre offset mix of ``dvrk`` the static error varies by about +-0.5 mm over the
#: workspace at 4-5 mm, so a narrower range is often impossible to draw (measured with
#: :func:`autosurg.sim.errors.draw_errors`, seeds 0-9: +-0.5 mm failed 8/10 draws at 4 mm).
TIP_ERROR_SPREAD_MM = 0.75


def with_tip_error(
    profile: RealismProfile, tip_error_mm: float, spread_mm: float = TIP_ERROR_SPREAD_MM
) -> RealismProfile:
    """``profile`` with its static tool-tip error set to about ``tip_error_mm`` (mm) and every
    other field kept (backlash, reading noise, camera, calibration, contact).

    The hidden joint and remote-centre offsets keep the profile's mix (their sigmas) and are
    scaled together (:func:`autosurg.sim.errors.draw_errors`) so that the static tip error
    lies in ``[tip_error_mm - spread_mm, tip_error_mm + spread_mm]`` (clipped at 0) at every
    pose of the task workspace. ``tip_error_mm = 0`` sets the offsets to zero instead (a range
    cannot be met by scaling towards nothing); the backlash and the reading noise stay, so the
    total error is then the backlash's alone (under 0.2 mm at ``dvrk``). The new profile is
    named ``<name>-tip<mm>mm``, e.g. ``dvrk-tip3mm``.

    Raises
    ------
    InputError
        for a negative or non-finite level or spread, or a profile without offsets to scale.
    """
    import math

    if not (_is_number(tip_error_mm) and math.isfinite(tip_error_mm) and 0 <= tip_error_mm <= 20):
        raise InputError(f"Expected a tip error between 0 and 20 mm, got {tip_error_mm!r}.")
    if not (_is_number(spread_mm) and math.isfinite(spread_mm) and spread_mm > 0):
        raise InputError(f"Expected a positive tip-error spread in mm, got {spread_mm!r}.")
    k = profile.kinematics
    level = float(tip_error_mm)
    if level == 0:
        kin = dataclasses.replace(
            k, tip_error_mm=None, outer_offset_deg=0.0, insertion_offset_mm=0.0, wrist_offset_deg=0.0, rcm_offset_mm=0.0
        )
    else:
        if not (k.outer_offset_deg or k.insertion_offset_mm or k.wrist_offset_deg or k.rcm_offset_mm):
            raise InputError(
                f"realism profile {profile.name!r} has no joint or remote-centre offsets to scale to a tip error."
            )
        kin = dataclasses.replace(k, tip_error_mm=(max(0.0, level - spread_mm), level + spread_mm))
    label = f"{level:g}".replace(".", "p")
    return dataclasses.replace(
        profile,
        name=f"{profile.name}-tip{label}mm",
        kinematics=kin,
        description=f"{profile.name} with a static tip error of about {level:g} mm "
        f"(+-{spread_mm:g} mm over the workspace); other fields as {profile.name}",
    )


def field_table(profiles: tuple[RealismProfile, ...] = (IDEAL, IDEAL_CONTACT, DVRK, HARSH)) -> list[dict[str, Any]]:
    """One row per field: ``field`` (section.name), ``unit``, the value in each profile by
    name, ``meaning`` and ``source`` (for README and reports)."""
    rows = []
    for section, cls in _SECTIONS.items():
        for f in dataclasses.fields(cls):
            row = {"field": f"{section}.{f.name}", "unit": f.metadata["unit"]}
            for p in profiles:
                row[p.name] = _plain(getattr(getattr(p, section), f.name))
            row["meaning"], row["source"] = f.metadata["doc"], f.metadata["source"]
            rows.append(row)
    return rows


__all__ = [
    "CalibrationErrors",
    "CameraErrors",
    "ContactModel",
    "DVRK",
    "HARSH",
    "IDEAL",
    "IDEAL_CONTACT",
    "KinematicErrors",
    "PROFILES",
    "RealismProfile",
    "TIP_ERROR_SPREAD_MM",
    "field_table",
    "load_realism",
    "with_tip_error",
]
