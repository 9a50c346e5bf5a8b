"""Campaign specs: what a campaign runs, as a YAML file or a built-in (``smoke``, ``paper``,
``robustness``, in ``specs/``).

Fields (every one but ``name`` optional; defaults in brackets)::

    name: robustness              # names the campaign in its report
    episodes: 1000                # [20] number of episodes, 1..100000
    seed: 0                       # [0] master seed: every episode is derived from it
    scenarios:                    # [random, the generator's defaults]
      random: {min_rings: 1, max_rings: 4, weights: {base: 0.4, ...}, jitter_pegs: 0.0}
      # or files: [a, a-transfer, b, c, complete, path/to/file.yaml]  (episode i runs files[i % n])
    profiles: [dvrk]              # [dvrk] realism profiles (built-in names); each episode draws one
    faults: {mix: random, kinds: {slip: 1, grasp_miss: 1, push: 1, drop_frames: 1, occlude: 1},
             per_episode: [1, 2], window_s: [1, 12], place_s: [2, 10]}
      # or {mix: default} (the scenario's default schedule), {mix: none}, or a list of faults
    modes: [sequential, parallel] # [scenario] planning modes each episode draws from, or [scenario]
    optimize: scenario            # [scenario] true, false, a probability in [0, 1], or scenario
    sensor: camera                # [camera] camera + perception, or oracle (ground truth; to isolate a cause)
    calibrate: auto               # [auto] calibrate at start whenever the profile has errors; true, false
    time_budget_s: auto           # [auto] simulated budget: 40 s + 20 s per ring, or a number
    wall_budget_s: 600            # [600] wall-clock budget of one episode (the runner ends it then)
    targets: {success_rate: 0.95, unsafe_events: 0}   # [none] checked in the summary
    reports: failed               # [failed] an episode report.html for failed/unsafe episodes, all, or none

A random scenario's own planning mode and optimisation are the generator's draw (its
``modes`` and ``optimize`` fields); ``modes``/``optimize`` here override them when given.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from autosurg.world import InputError
from autosurg.world.yaml_errors import invalid_yaml

from .faultmix import FaultMix
from .generator import PATTERNS, GeneratorSpec

BUILTIN_SPECS: tuple[str, ...] = ("smoke", "paper", "robustness")
MAX_EPISODES = 100_000
_FIELDS = (
    "name",
    "description",
    "episodes",
    "seed",
    "scenarios",
    "profiles",
    "faults",
    "modes",
    "optimize",
    "sensor",
    "calibrate",
    "time_budget_s",
    "wall_budget_s",
    "targets",
    "reports",
)
TARGET_KEYS = ("success_rate", "unsafe_events")


class SpecError(InputError):
    """A campaign spec that cannot be used (one sentence naming the field)."""


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed, checked campaign spec (module docstring). ``data`` is the normalised mapping
    (written to ``DIR/campaign.json``; :meth:`digest` identifies it for ``--resume``)."""

    name: str
    episodes: int
    seed: int
    generator: GeneratorSpec | None
    files: tuple[str, ...]
    profiles: tuple[str, ...]
    faults: str | FaultMix | tuple
    modes: tuple[str, ...]
    optimize: str | float
    sensor: str
    calibrate: str | bool
    time_budget_s: str | float
    wall_budget_s: float
    targets: dict = field(default_factory=dict)
    description: str = ""
    reports: str = "failed"
    data: dict = field(default_factory=dict)

    def digest(self) -> str:
        """sha256 of the normalised spec: a resumed campaign must have the same."""
        return hashlib.sha256(json.dumps(self.data, sort_keys=True).encode()).hexdigest()


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _int(where: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise SpecError(f"{where} must be an integer from {lo} to {hi}, got {v!r}.")
    return int(v)


def _generator(where: str, data: Any) -> GeneratorSpec:
    if data is None:
        return GeneratorSpec()
    if not isinstance(data, dict):
        raise SpecError(f"{where}: scenarios.random must be a mapping of generator fields, got {type(data).__name__}.")
    allowed = {"min_rings", "max_rings", "weights", "modes", "optimize", "jitter_pegs"}
    unknown = sorted(set(map(str, data)) - allowed)
    if unknown:
        raise SpecError(
            f"{where}: scenarios.random field {unknown[0]!r} is unknown; allowed: {', '.join(sorted(allowed))}."
        )
    kw: dict[str, Any] = {}
    for k in ("min_rings", "max_rings"):
        if k in data:
            kw[k] = _int(f"{where}: scenarios.random.{k}", data[k], 1, 4)
    if "weights" in data:
        w = data["weights"]
        if not isinstance(w, dict) or not w or not all(isinstance(k, str) and _is_num(v) for k, v in w.items()):
            raise SpecError(f"{where}: scenarios.random.weights must map patterns ({', '.join(PATTERNS)}) to numbers.")
        kw["weights"] = tuple((k, float(v)) for k, v in w.items())
    if "modes" in data:
        kw["modes"] = _modes(f"{where}: scenarios.random.modes", data["modes"], allow_scenario=False)
    if "optimize" in data:
        o = data["optimize"]
        if isinstance(o, bool):
            o = float(o)
        if not _is_num(o):
            raise SpecError(f"{where}: scenarios.random.optimize must be a probability in [0, 1], got {o!r}.")
        kw["optimize"] = float(o)
    if "jitter_pegs" in data:
        if not _is_num(data["jitter_pegs"]):
            raise SpecError(
                f"{where}: scenarios.random.jitter_pegs must be a number of metres, got {data['jitter_pegs']!r}."
            )
        kw["jitter_pegs"] = float(data["jitter_pegs"])
    try:
        return GeneratorSpec(**kw)
    except InputError as exc:
        raise SpecError(f"{where}: scenarios.random: {exc}") from None


def _modes(where: str, v: Any, allow_scenario: bool = True) -> tuple[str, ...]:
    from autosurg.world.scenario import MODES

    allowed = tuple(MODES) + (("scenario",) if allow_scenario else ())
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not v or not all(isinstance(m, str) and m in allowed for m in v):
        raise SpecError(f"{where} must be a non-empty list of {', '.join(allowed)}, got {v!r}.")
    if "scenario" in v and len(v) > 1:
        raise SpecError(f"{where}: 'scenario' cannot be mixed with planning modes.")
    return tuple(v)


def _files(where: str, v: Any, base: Path | None) -> tuple[str, ...]:
    from autosurg.world import load_scenario

    if not isinstance(v, list) or not v or not all(isinstance(f, str) and f.strip() for f in v):
        raise SpecError(f"{where}: scenarios.files must be a non-empty list of built-in names or YAML paths.")
    if len(v) > 1000:
        raise SpecError(f"{where}: scenarios.files lists {len(v)} files; at most 1000.")
    out = []
    from autosurg.world.scenario import builtin_names

    for f in v:
        if f not in builtin_names() and base is not None and not Path(f).is_absolute():
            f = str((base / f).resolve())
        try:
            load_scenario(f)
        except InputError as exc:
            raise SpecError(f"{where}: scenarios.files: {exc}") from None
        out.append(f)
    return tuple(out)


def _faults(where: str, v: Any, random: bool) -> str | FaultMix | tuple:
    from autosurg.sim.faults import Fault

    if v is None:
        v = {"mix": "random"} if random else {"mix": "default"}
    if isinstance(v, list):
        if len(v) > 100:
            raise SpecError(f"{where}: faults lists {len(v)} faults; at most 100.")
        try:
            return tuple(Fault.from_dict(d) for d in v)
        except (InputError, TypeError, ValueError) as exc:
            raise SpecError(f"{where}: faults: {_short(exc)}") from None
    if not isinstance(v, dict) or v.get("mix") not in ("random", "default", "none"):
        raise SpecError(f"{where}: faults must be a list of faults or a mapping with mix: random, default or none.")
    if v["mix"] != "random":
        if len(v) > 1:
            raise SpecError(f"{where}: faults with mix: {v['mix']} takes no other field.")
        return str(v["mix"])
    try:
        return FaultMix.from_dict(v)
    except InputError as exc:
        raise SpecError(f"{where}: {exc}") from None


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text if text.endswith(".") else text + "."


def parse_spec(data: Any, source: str = "campaign spec", base: Path | None = None) -> CampaignSpec:
    """Check a spec mapping (parsed YAML) and return the :class:`CampaignSpec`.

    ``base`` resolves relative scenario paths (the spec file's directory).

    Raises
    ------
    SpecError
        one sentence naming ``source``, the field and what was allowed.
    """
    from autosurg.sim.realism import PROFILES

    w = source
    if not isinstance(data, dict):
        raise SpecError(f"{w}: expected a mapping of campaign fields, got {type(data).__name__}.")
    unknown = sorted(set(map(str, data)) - set(_FIELDS))
    if unknown:
        raise SpecError(f"{w}: field {unknown[0]!r} is unknown; allowed: {', '.join(_FIELDS)}.")
    name = data.get("name", "campaign")
    if not isinstance(name, str) or not name.strip() or len(name) > 100:
        raise SpecError(f"{w}: name must be a non-empty string of at most 100 characters, got {name!r}.")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise SpecError(f"{w}: description must be a string.")
    episodes = _int(f"{w}: episodes", data.get("episodes", 20), 1, MAX_EPISODES)
    seed = _int(f"{w}: seed", data.get("seed", 0), 0, 2**32 - 1)
    sc = data.get("scenarios", {"random": None})
    if not isinstance(sc, dict) or len(sc) != 1 or next(iter(sc)) not in ("random", "files"):
        raise SpecError(f"{w}: scenarios must be a mapping with exactly one of random or files.")
    gen: GeneratorSpec | None = None
    files: tuple[str, ...] = ()
    if "random" in sc:
        gen = _generator(w, sc["random"])
    else:
        files = _files(w, sc["files"], base)
    profiles = data.get("profiles", ["dvrk"])
    if isinstance(profiles, str):
        profiles = [profiles]
    if (
        not isinstance(profiles, list)
        or not profiles
        or not all(isinstance(p, str) and p in PROFILES for p in profiles)
    ):
        raise SpecError(f"{w}: profiles must be a non-empty list of {', '.join(PROFILES)}, got {profiles!r}.")
    faults = _faults(w, data.get("faults"), gen is not None)
    modes = _modes(f"{w}: modes", data.get("modes", "scenario"))
    opt = data.get("optimize", "scenario")
    if not (opt == "scenario" or isinstance(opt, bool) or (_is_num(opt) and 0 <= opt <= 1)):
        raise SpecError(f"{w}: optimize must be true, false, a probability in [0, 1] or scenario, got {opt!r}.")
    opt = float(opt) if isinstance(opt, bool) or _is_num(opt) else "scenario"
    sensor = data.get("sensor", "camera")
    if sensor not in ("camera", "oracle"):
        raise SpecError(f"{w}: sensor must be camera or oracle, got {sensor!r}.")
    cal = data.get("calibrate", "auto")
    if cal != "auto" and not isinstance(cal, bool):
        raise SpecError(f"{w}: calibrate must be auto, true or false, got {cal!r}.")
    tb = data.get("time_budget_s", "auto")
    if tb != "auto" and not (_is_num(tb) and 0 < tb <= 1e5):
        raise SpecError(f"{w}: time_budget_s must be auto or a number of seconds in (0, 100000], got {tb!r}.")
    wb = data.get("wall_budget_s", 600)
    if not (_is_num(wb) and 0 < wb <= 1e6):
        raise SpecError(f"{w}: wall_budget_s must be a number of seconds in (0, 1000000], got {wb!r}.")
    targets = data.get("targets", {}) or {}
    if not isinstance(targets, dict) or not set(map(str, targets)) <= set(TARGET_KEYS):
        raise SpecError(f"{w}: targets must map some of {', '.join(TARGET_KEYS)} to numbers.")
    if not all(_is_num(v) for v in targets.values()):
        raise SpecError(f"{w}: every target must be a number.")
    if "success_rate" in targets and not 0 <= targets["success_rate"] <= 1:
        raise SpecError(f"{w}: targets.success_rate must lie in [0, 1].")
    reports = data.get("reports", "failed")
    if reports not in ("failed", "all", "none"):
        raise SpecError(f"{w}: reports must be failed, all or none, got {reports!r}.")
    scenarios: dict[str, object] = {"files": list(files)}
    if gen is not None:
        scenarios = {
            "random": {
                "min_rings": gen.min_rings,
                "max_rings": gen.max_rings,
                "weights": dict(gen.weights),
                "modes": list(gen.modes),
                "optimize": gen.optimize,
                "jitter_pegs": gen.jitter_pegs,
            }
        }
    norm = {
        "name": name,
        "description": desc,
        "episodes": episodes,
        "seed": seed,
        "scenarios": scenarios,
        "profiles": list(profiles),
        "faults": faults.to_dict()
        if isinstance(faults, FaultMix)
        else ({"mix": faults} if isinstance(faults, str) else [_fault_dict(f) for f in faults]),
        "modes": list(modes),
        "optimize": opt,
        "sensor": sensor,
        "calibrate": cal,
        "time_budget_s": tb,
        "wall_budget_s": float(wb),
        "targets": {k: float(v) for k, v in targets.items()},
        "reports": reports,
    }
    return CampaignSpec(
        name,
        episodes,
        seed,
        gen,
        files,
        tuple(profiles),
        faults,
        modes,
        opt,
        sensor,
        cal,
        tb if tb == "auto" else float(tb),
        float(wb),
        norm["targets"],
        desc,
        reports,
        norm,
    )


def _fault_dict(f: Any) -> dict:
    from autosurg.execution.faultspec import describe_faults

    return describe_faults((f,))[0]


def load_spec(name_or_path: str | Path) -> CampaignSpec:
    """A built-in spec by name (:data:`BUILTIN_SPECS`) or a YAML file by path.

    Raises
    ------
    SpecError
        for a missing or unreadable file, invalid YAML or any bad field.
    """
    text_name = str(name_or_path)
    if text_name in BUILTIN_SPECS:
        text = (resources.files("autosurg.campaign") / "specs" / f"{text_name}.yaml").read_text()
        source, base = f"built-in campaign spec {text_name!r}", None
    else:
        path = Path(text_name)
        if not path.is_file():
            raise SpecError(
                f"campaign spec {text_name!r} is neither a built-in ({', '.join(BUILTIN_SPECS)}) nor a file."
            )
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise SpecError(f"campaign spec {path}: cannot be read ({type(exc).__name__}).") from None
        source, base = f"campaign spec {path}", path.resolve().parent
    try:
        data = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError, ValueError) as exc:
        raise SpecError(invalid_yaml(source, exc, text)) from None
    return parse_spec(data, source, base)


__all__ = ["BUILTIN_SPECS", "CampaignSpec", "MAX_EPISODES", "SpecError", "TARGET_KEYS", "load_spec", "parse_spec"]
