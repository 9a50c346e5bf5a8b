"""The ``--faults SPEC`` of ``autosurg run`` and the default fault schedules of the built-ins.

SPEC is one of

* ``none`` — no faults (also switches off a built-in scenario's default schedule);
* ``default`` — the scenario's default schedule (:data:`DEFAULT_FAULTS`; empty for most);
* a path to a YAML or JSON file: a list of fault mappings, or ``{faults: [...]}``; each
  mapping has the fields of :class:`autosurg.sim.faults.Fault` (``kind``, ``at_time`` or
  ``on_event``, ``ring``, ``arm``, ``peg``, ``delay``, ``duration``, ``distance``,
  ``probability``, ``count``);
* an inline list ``KIND@WHEN[:FIELD=VALUE,...]`` separated by ``;`` where WHEN is a time in
  seconds (``at_time``) or an event name (``grasp``, ``approach``), e.g.
  ``slip@grasp:ring=yellow,delay=0.5;drop_frames@4:duration=1``.

Default schedules reproduce the paper's runs: in ``a`` the first grasp of the yellow ring
fails — the ring slips out of PSM1's jaws 0.5 s after the grasp, during ``move(psm1,center)``
as in the paper's Fig. 5 — and the supervisor re-plans; in ``a-transfer`` PSM1's grasp at the
hand-over misses the red ring, and the supervisor re-plans the hand-over.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from autosurg.sim.faults import Fault
from autosurg.world import InputError

DEFAULT_FAULTS: dict[str, tuple[Fault, ...]] = {
    "a": (Fault("slip", on_event="grasp", ring="yellow", arm="psm1", delay=0.5),),
    "a-transfer": (Fault("grasp_miss", on_event="grasp", ring="red", arm="psm1"),),
}


def default_faults(scenario_name: str) -> tuple[Fault, ...]:
    """The default schedule of a built-in scenario (empty when it has none)."""
    return DEFAULT_FAULTS.get(scenario_name, ())


def parse_faults(spec: str | None, scenario_name: str) -> tuple[Fault, ...]:
    """Faults of a SPEC (see the module docstring); None means ``default``.

    Raises
    ------
    InputError
        naming the part of the SPEC that is wrong.
    """
    if spec is None or spec.strip() == "default":
        return default_faults(scenario_name)
    text = spec.strip()
    if text in ("none", ""):
        return ()
    path = Path(text)
    if path.suffix.lower() in (".yaml", ".yml", ".json") or path.is_file():
        if not path.is_file():
            raise InputError(f"--faults {text}: no such file.")
        try:
            data = json.loads(path.read_text()) if path.suffix.lower() == ".json" else yaml.safe_load(path.read_text())
        except (json.JSONDecodeError, yaml.YAMLError) as exc:
            raise InputError(f"--faults {text}: cannot be parsed ({exc.__class__.__name__}).") from None
        if isinstance(data, dict) and "faults" in data:
            data = data["faults"]
        if data is None:
            return ()
        if not isinstance(data, list):
            raise InputError(f"--faults {text}: expected a list of faults or a mapping with a 'faults' list.")
        return tuple(Fault.from_dict(d) for d in data)
    return tuple(_inline(part.strip()) for part in text.split(";") if part.strip())


def _inline(part: str) -> Fault:
    head, _, tail = part.partition(":")
    kind, at, when = head.partition("@")
    if not at or not when:
        raise InputError(f"--faults {part!r}: expected KIND@WHEN[:FIELD=VALUE,...], e.g. slip@grasp:ring=yellow.")
    fields: dict = {"kind": kind.strip()}
    try:
        fields["at_time"] = float(when)
    except ValueError:
        fields["on_event"] = when.strip()
    for item in filter(None, (s.strip() for s in tail.split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            raise InputError(f"--faults {part!r}: expected FIELD=VALUE, got {item!r}.")
        fields[key.strip()] = yaml.safe_load(value.strip())
    return Fault.from_dict(fields)


def describe_faults(faults: tuple[Fault, ...]) -> list[dict]:
    """JSON-ready description (non-default fields only)."""
    out = []
    base = Fault("slip", at_time=0.0)
    for f in faults:
        d = {"kind": f.kind}
        for name in f.__dataclass_fields__:
            v = getattr(f, name)
            if name != "kind" and v is not None and (name in ("at_time", "on_event") or v != getattr(base, name)):
                d[name] = v
        out.append(d)
    return out


__all__ = ["DEFAULT_FAULTS", "default_faults", "describe_faults", "parse_faults"]
