"""Print the README's benchmark tables from the JSON files in benchmarks/results/.

    python benchmarks/summarize.py            # after autosurg bench NAME --json benchmarks/results/NAME.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def ms(value: float | None) -> str:
    return "" if value is None else f"{value * 1e3:.1f}"


def planning(doc: dict) -> list[str]:
    out = ["| row | horizon | ours (ms) | baseline (ms) | × baseline | Fast Downward (ms) | × Fast Downward | paper (ms) |",
           "|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        if r["name"].startswith("replan/"):
            continue
        base = ms(r["baseline_median_s"]) + (" (budget hit)" if r.get("baseline_timed_out") else "")
        speed = f"{r['speedup_vs_baseline']:.1f}" + ("+" if r.get("baseline_timed_out") else "")
        fd = ms(r.get("fast_downward_median_s")) + ("" if r["name"].split("/")[1] == "sequential" else " (seq.)")
        out.append(f"| {r['name']} | {r['horizon']} | {ms(r['median_s'])} | {base} | {speed} | "
                   f"{fd} | {r.get('speedup_vs_fast_downward', 0):.1f} | {ms(r.get('paper_s'))} |")
    out += ["", "| re-plan after one changed fact | horizon | median (ms) |", "|---|---|---|"]
    out += [f"| {r['name']} ({r['change']}) | {r['horizon']} | {ms(r['median_s'])} |" for r in doc["rows"] if r["name"].startswith("replan/")]
    return out


def generic(doc: dict) -> list[str]:
    out = ["| row | median | runs | figures |", "|---|---|---|---|"]
    for r in doc["rows"]:
        extra = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()
                          if k not in ("name", "median_s", "runs") and not isinstance(v, (dict, list)))
        out.append(f"| {r['name']} | {r['median_s']:.4g} s | {r['runs']} | {extra} |")
    return out


def main() -> None:
    for path in sorted(RESULTS.glob("*.json")):
        doc = json.loads(path.read_text())
        m = doc["machine"]
        print(f"### `autosurg bench {doc['benchmark']}`\n")
        print(f"{m['cpu']}, {m['cores']} cores, Python {m['python']}.\n")
        print("\n".join(planning(doc) if doc["benchmark"] == "planning" else generic(doc)))
        print()


if __name__ == "__main__":
    sys.exit(main())
