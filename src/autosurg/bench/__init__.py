"""Benchmarks behind ``autosurg bench NAME``, with the references they compare against.

Every benchmark is a module ``autosurg.bench.<name>`` exposing
``run(repeat: int | None, console) -> list[dict]`` that returns its rows in the format of
DESIGN.md (``name``, ``median_s``, ``runs``, references as ``<ref>_median_s`` and
``speedup_vs_<ref>``, accuracy figures with their unit in the key). The shared plumbing
(timing, machine description, table, JSON file) is in :mod:`autosurg.bench.common`.
"""

#: benchmark name -> module that implements it (imported only when asked for, so a missing
#: optional reference of one benchmark never breaks another).
BENCHMARKS: dict[str, str] = {
    "planning": "autosurg.bench.planning",
    "motion": "autosurg.bench.motion",
    "sim": "autosurg.bench.sim",
    "vision": "autosurg.bench.vision",
    "run": "autosurg.bench.run",
    "realism": "autosurg.bench.realism",
    "campaign": "autosurg.bench.campaign",
}
