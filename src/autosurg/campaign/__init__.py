"""Campaigns: many randomised episodes, locally or on a Ray cluster, and their statistics.

* :mod:`.spec` — campaign specs (YAML or the built-ins ``smoke``, ``paper``, ``robustness``);
* :mod:`.generator` — valid random scenario files from a seed;
* :mod:`.faultmix` — per-episode seeds and seeded random fault mixes;
* :mod:`.episodes` — each episode derived from the master seed, written to
  ``DIR/episodes/<i>/episode.yaml``, run, replayed (``autosurg run --replay``);
* :mod:`.pool` / :mod:`.ray_runner` — a local process pool, Ray tasks on a cluster;
* :mod:`.store` — the append-only, fsynced ``results.jsonl`` (resume after any kill);
* :mod:`.metrics`, :mod:`.summary`, :mod:`.report` — per-episode records, ``summary.json``
  and ``report.html``.

Notation: episode ``i`` of a campaign is addressed by its index everywhere (record field
``index``, directory ``episodes/<i>``).
"""

from .episodes import EpisodePlan, plan_episode, run_plan, trace_digest
from .faultmix import DISTURBANCES, FaultMix, episode_seeds, random_fault_mix, sim_budget_s
from .generator import GeneratorSpec, random_scenario, random_scenario_data, random_scenario_yaml, ring_patterns
from .metrics import wilson_interval
from .runner import run_campaign
from .spec import BUILTIN_SPECS, CampaignSpec, SpecError, load_spec, parse_spec
from .store import ResultsStore
from .summary import summarise

__all__ = [
    "BUILTIN_SPECS",
    "CampaignSpec",
    "DISTURBANCES",
    "EpisodePlan",
    "FaultMix",
    "GeneratorSpec",
    "ResultsStore",
    "SpecError",
    "episode_seeds",
    "load_spec",
    "parse_spec",
    "plan_episode",
    "random_fault_mix",
    "random_scenario",
    "random_scenario_data",
    "random_scenario_yaml",
    "ring_patterns",
    "run_campaign",
    "run_plan",
    "sim_budget_s",
    "summarise",
    "trace_digest",
    "wilson_interval",
]
