"""``DIR/report.html``: a self-contained page of a campaign's summary (:mod:`.summary`):
success with its Wilson interval, per profile and fault kind, re-plans, the distributions
of task time per ring and of planning time (PNG plots inlined), unsafe events and failed
episodes linked to their own ``episodes/<i>/report.html``, failure modes by stated reason."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import Any

_CSS = """body{font-family:system-ui,sans-serif;max-width:1000px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}.bad{color:#b00}.ok{color:#070}img{max-width:100%}"""


def _pct(v: float | None) -> str:
    return "—" if v is None else f"{100 * v:.1f} %"


def _interval(iv: list | None) -> str:
    return "—" if not iv else f"[{100 * iv[0]:.1f}, {100 * iv[1]:.1f}] %"


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def _plots(s: dict) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    ring = s["task_time_per_ring_s"]["values"]
    if ring:
        fig, ax = plt.subplots(figsize=(6, 3.2), dpi=100)
        ax.hist(ring, bins=min(30, max(5, len(ring) // 3)), color="#4a7")
        ref = s["references"]["berkeley_autonomous"]["time_per_transfer_s"]
        ax.axvline(ref, color="#b00", linestyle="--", label=f"Berkeley autonomous, {ref} s per transfer")
        ax.axvline(
            s["references"]["surgical_resident"]["time_per_transfer_s"],
            color="#555",
            linestyle=":",
            label="surgical resident, 8.6 s",
        )
        ax.set_xlabel("simulated task time per ring (s), successful episodes")
        ax.set_ylabel("episodes")
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(("Task time per ring", _png(fig)))
    plan = s["planning_s"]["values"]
    if plan:
        fig, ax = plt.subplots(figsize=(6, 3.2), dpi=100)
        ax.hist([v * 1000 for v in plan], bins=min(40, max(5, len(plan) // 4)), color="#47a")
        ax.set_xlabel("planning time per planner call (ms, wall)")
        ax.set_ylabel("planner calls")
        fig.tight_layout()
        out.append(("Planning time", _png(fig)))
    hist = s["replans_histogram"]
    if hist:
        fig, ax = plt.subplots(figsize=(4.5, 2.8), dpi=100)
        keys = sorted(hist, key=int)
        ax.bar([int(k) for k in keys], [hist[k] for k in keys], color="#a74")
        ax.set_xlabel("re-plans per episode")
        ax.set_ylabel("episodes")
        fig.tight_layout()
        out.append(("Re-plans per episode", _png(fig)))
    return out


def _a(link: str | None, text: str) -> str:
    return f"<a href='{html.escape(link)}'>{html.escape(text)}</a>" if link else html.escape(text)


def render(s: dict) -> str:
    """The report page of a summary."""
    e = html.escape
    h = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>campaign {e(str(s['campaign']))}</title>"
        f"<style>{_CSS}</style></head><body>"
    ]
    h.append(f"<h1>Campaign {e(str(s['campaign']))}</h1>")
    if not s["complete"]:
        h.append(
            f"<p class='bad'>Incomplete: {s['episodes']} of {s['planned_episodes']} episodes recorded "
            f"(continue with <code>--resume</code>).</p>"
        )
    h.append(
        f"<p><b>Success {s['succeeded']}/{s['episodes']} = {_pct(s['success_rate'])}</b>, Wilson 95 % interval "
        f"{_interval(s['success_interval'])}. Unsafe events: {s['unsafe_events']}. Re-plans per episode: "
        f"{s['replans_per_episode']}. Crashed or overrun episodes: {s['errors']}.</p>"
    )
    r = s["references"]
    tpr = s["task_time_per_ring_s"]
    h.append(
        f"<p>Task time per ring (simulated, successful episodes): median {tpr['median']} s, 95th percentile "
        f"{tpr['p95']} s over {tpr['n']} episodes. References: Berkeley's autonomous dVRK peg transfer "
        f"{_pct(r['berkeley_autonomous']['success_rate'])}, {r['berkeley_autonomous']['time_per_transfer_s']} s per "
        f"transfer; a surgical resident {_pct(r['surgical_resident']['success_rate'])}, "
        f"{r['surgical_resident']['time_per_transfer_s']} s.</p>"
    )
    if s["targets"]:
        h.append("<h2>Targets</h2><table><tr><th class='l'>target</th><th>measured</th><th>met</th></tr>")
        for t in s["targets"]:
            cls = "ok" if t["met"] else "bad"
            h.append(
                f"<tr><td class='l'>{e(t['key'])} {e(t['op'])} {t['value']}</td><td>{t['measured']}</td>"
                f"<td class='{cls}'>{'yes' if t['met'] else 'no'}</td></tr>"
            )
        h.append("</table>")
    h.append(
        "<h2>Per profile</h2><table><tr><th class='l'>profile</th><th>episodes</th><th>success</th><th>95 % interval</th>"
        "<th>episodes with a failure</th><th>recovered</th><th>recovery rate</th></tr>"
    )
    for p, g in s["by_profile"].items():
        h.append(
            f"<tr><td class='l'>{e(p)}</td><td>{g['episodes']}</td><td>{_pct(g['success_rate'])}</td>"
            f"<td>{_interval(g['success_interval'])}</td><td>{g['episodes_with_failure']}</td><td>{g['recovered']}</td>"
            f"<td>{_pct(g['recovery_rate'])}</td></tr>"
        )
    h.append(
        "</table><h2>Per fault kind</h2><table><tr><th class='l'>kind</th><th>scheduled in</th><th>success</th>"
        "<th>95 % interval</th><th>fired in</th><th>recovered</th><th>recovery rate</th></tr>"
    )
    for k, g in s["by_fault_kind"].items():
        h.append(
            f"<tr><td class='l'>{e(k)}</td><td>{g['episodes']}</td><td>{_pct(g['success_rate'])}</td>"
            f"<td>{_interval(g['success_interval'])}</td><td>{g['fired_in']}</td><td>{g['recovered']}</td>"
            f"<td>{_pct(g['recovery_rate'])}</td></tr>"
        )
    h.append("</table>")
    for title, uri in _plots(s):
        h.append(f"<h2>{e(title)}</h2><img alt='{e(title)}' src='{uri}'>")
    h.append("<h2>Unsafe events</h2>")
    if not s["unsafe_episodes"]:
        h.append("<p class='ok'>None.</p>")
    else:
        h.append(
            "<table><tr><th class='l'>episode</th><th>events</th><th class='l'>kinds</th><th>closest tips (mm)</th></tr>"
        )
        for u in s["unsafe_episodes"]:
            kinds = ", ".join(f"{k} {v}" for k, v in u["by_kind"].items() if v)
            h.append(
                f"<tr><td class='l'>{_a(u['report'], 'episode ' + str(u['index']))}</td><td>{u['unsafe_events']}</td>"
                f"<td class='l'>{e(kinds)}</td><td>{u['min_tip_distance_mm']}</td></tr>"
            )
        h.append("</table>")
    h.append("<h2>Failure modes (by the supervisor's stated reason)</h2>")
    if not s["failure_modes"]:
        h.append("<p class='ok'>No failed episode.</p>")
    else:
        h.append("<table><tr><th>count</th><th class='l'>reason</th><th class='l'>episodes</th></tr>")
        links = {f["index"]: f["report"] for f in s["failed_episodes"]}
        for m in s["failure_modes"]:
            eps = ", ".join(_a(links.get(i), str(i)) for i in m["episodes"][:50])
            more = f" and {len(m['episodes']) - 50} more" if len(m["episodes"]) > 50 else ""
            h.append(f"<tr><td>{m['count']}</td><td class='l'>{e(m['reason'])}</td><td class='l'>{eps}{more}</td></tr>")
        h.append(
            "</table><h2>Failed episodes</h2><table><tr><th class='l'>episode</th><th class='l'>scenario</th>"
            "<th class='l'>profile</th><th class='l'>stop</th><th class='l'>reason</th></tr>"
        )
        for f in s["failed_episodes"]:
            h.append(
                f"<tr><td class='l'>{_a(f['report'], 'episode ' + str(f['index']))}</td><td class='l'>{e(str(f['scenario']))}</td>"
                f"<td class='l'>{e(str(f['profile']))}</td><td class='l'>{e(str(f['stop']))}</td>"
                f"<td class='l'>{e(str(f['reason']))}</td></tr>"
            )
        h.append("</table>")
    h.append(
        f"<p>Wall time {s['wall_s']['total']} s in total (median {s['wall_s']['median']} s per episode); "
        f"simulated over wall time {s['realtime_factor']}.</p></body></html>"
    )
    return "\n".join(h)


def write_report(summary: dict, path: str | Path) -> Path:
    path = Path(path)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(render(summary))
    tmp.replace(path)
    return path


__all__ = ["render", "write_report"]
