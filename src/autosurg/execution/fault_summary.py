"""What became of each injected fault: fired or not, what the supervisor noticed, and whether
it was absorbed online or caused a re-plan.

The simulator's fault log is ground truth; the supervisor never reads it. This summary is
made afterwards, for the person reading the run: it pairs each firing with the first failure
the supervisor recorded at or after it (and before the next firing), or with the first scene
change it saw in that window if that came earlier (:mod:`.scene_watch`: a ring that appeared,
a goal that changed; the plan after it is the re-plan), else with the first online correction
there. The pairing is by time, so it says "next failure after it", not "caused by it".
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial


@dataclass(frozen=True)
class FaultFate:
    """One row: the firing (or the trigger that could not act) and what followed.

    ``outcome`` is one of ``replanned``, ``ended_episode`` (a failure with no re-plan after it),
    ``absorbed_online``, ``unnoticed`` or ``not_fired``.
    """

    time: float
    kind: str
    detail: str
    fired: bool
    noticed: str
    outcome: str
    plan: int | None = None

    def sentence(self) -> str:
        """The row as one sentence for the console."""
        head = f"fault {self.kind} at {self.time:.2f} s: {self.detail.rstrip('.')}"
        if not self.fired:
            return f"{head} (did not fire)"
        tail = {
            "replanned": f"the supervisor noticed: {self.noticed.rstrip('.')}; re-planned (plan {self.plan})",
            "ended_episode": f"the supervisor noticed: {self.noticed.rstrip('.')}; the episode ended there",
            "absorbed_online": f"absorbed online: {self.noticed.rstrip('.')}",
            "unnoticed": "the supervisor noticed no failure: the running actions absorbed it",
        }[self.outcome]
        return f"{head}; {tail}"


def fault_fates(
    fault_log: list[dict], failures: list[dict], recoveries: list[dict], records: list[dict]
) -> list[FaultFate]:
    """Each fault log entry (``time``, ``kind``, ``detail``, ``fired``) with what followed it.

    Parameters
    ----------
    fault_log : the injector's records, in time order
    failures : the supervisor's failures (``time``, ``message``, ``plan``)
    recoveries : the supervisor's recoveries (``t``, ``new_plan``)
    records : the episode log's records (``correction``, ``scene_change`` and ``plan`` events
        are read)
    """
    fired_times = sorted(r["time"] for r in fault_log if r["fired"])
    corrections = [r for r in records if r.get("event") == "correction"]
    changes = [r for r in records if r.get("event") == "scene_change"]
    plans = [r for r in records if r.get("event") == "plan"]
    used: set[int] = set()
    out = []
    for r in fault_log:
        fate = partial(FaultFate, r["time"], r["kind"], r["detail"])
        if not r["fired"]:
            out.append(fate(False, "", "not_fired"))
            continue
        later = [t for t in fired_times if t > r["time"]]
        until = later[0] if later else float("inf")
        failure = next((i for i, f in enumerate(failures) if i not in used and r["time"] <= f["time"] < until), None)
        change = next((c for c in changes if r["time"] <= c["t"] < until), None)
        if change is not None and failure is not None and failures[failure]["time"] < change["t"]:
            change = None  # the failure came first
        if failure is not None and change is None:
            used.add(failure)
            f = failures[failure]
            plan = next((rec["new_plan"] for rec in recoveries if rec["t"] >= f["time"]), None)
            out.append(
                fate(
                    True,
                    f"{f['message']} (at {f['time']:.2f} s, in {f.get('action', '')})",
                    "replanned" if plan is not None else "ended_episode",
                    plan,
                )
            )
            continue
        if change is not None:
            plan = next((p["version"] for p in plans if p["t"] >= change["t"]), None)
            out.append(
                fate(
                    True,
                    f"scene change: {change.get('message', '')} (at {change['t']:.2f} s)",
                    "replanned" if plan is not None else "ended_episode",
                    plan,
                )
            )
            continue
        corr = next((c for c in corrections if r["time"] <= c["t"] < until), None)
        if corr is not None:
            out.append(
                fate(
                    True, f"{corr.get('kind')} correction of {corr.get('arm')} at {corr['t']:.2f} s", "absorbed_online"
                )
            )
            continue
        out.append(fate(True, "", "unnoticed"))
    return out


__all__ = ["FaultFate", "fault_fates"]
