"""The self-contained ``report.html`` of an episode, for a human supervisor.

One HTML file, no external resources (images are PNG embedded as base64, the timeline is
inline SVG): the verdict (success only when the supervisor and the simulator's ground truth
agree), what each of them said, how the episode ended, safety figures, a
timeline of each arm's actions (failures marked), every plan version with the facts it was
made from and its explanation, failures and recoveries, camera frames at key moments, and
plots of the executed tool-tip trajectories (commanded and measured).
"""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.world import ARMS

from .instrument import INSTRUMENT_PEG_CLEARANCE
from .monitor import CLEARANCE_RANGE, PEG_CONTACT, UNSAFE_TIP_DISTANCE

if TYPE_CHECKING:  # the episode module imports this one
    from .episode import EpisodeResult

KIND_COLOURS = {
    "move_ring": "#4e79a7",
    "move_peg": "#59a14f",
    "move_center": "#b07aa1",
    "grasp": "#f28e2b",
    "release": "#edc948",
    "extract": "#76b7b2",
    "helper": "#bab0ac",
    "retreat": "#d7d2cc",
}


def _png(fig_or_rgb: Any, scale: float = 1.0) -> str:
    import cv2

    if isinstance(fig_or_rgb, np.ndarray):
        img = fig_or_rgb
        if scale != 1.0:
            img = cv2.resize(img, (int(img.shape[1] * scale), int(img.shape[0] * scale)), interpolation=cv2.INTER_AREA)
        ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        data = buf.tobytes()
    else:
        bio = io.BytesIO()
        fig_or_rgb.savefig(bio, format="png", dpi=90, bbox_inches="tight")
        data = bio.getvalue()
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _kind(atom: str) -> str:
    if atom.startswith("approach"):
        return "helper"
    name = atom.split("(", 1)[0]
    if name == "move":
        return "move_" + atom[:-1].split(",")[1]
    return name


def timeline_svg(actions: list, failures: list, t_end: float, width: int = 1000) -> str:
    """Inline SVG: one lane per arm, a bar per action (colour by kind, red outline when it
    failed, hatched when stopped; the released arms' returns home, ``retreat(Arm)``, pale),
    red markers at failures, a time axis in seconds."""
    lane_h, left, top = 34, 60, 10
    t_end = max(t_end, 1e-3)
    sx = (width - left - 10) / t_end
    h = top + lane_h * len(ARMS) + 44
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{h}" font-family="sans-serif" font-size="11">'
    ]
    for i, arm in enumerate(ARMS):
        y = top + i * lane_h
        out.append(
            f'<text x="4" y="{y + 20}">{arm}</text><line x1="{left}" y1="{y + lane_h - 2}" x2="{width - 10}" y2="{y + lane_h - 2}" stroke="#ddd"/>'
        )
    for a in actions:
        i = ARMS.index(a.arm)
        y = top + i * lane_h + 4
        t1 = a.t1 if math.isfinite(a.t1) else t_end
        x, w = left + a.t0 * sx, max((t1 - a.t0) * sx, 1.5)
        colour = KIND_COLOURS.get(_kind(a.atom), "#999")
        stroke = (
            ' stroke="#d62728" stroke-width="2"'
            if a.status == "failed"
            else (' stroke="#555" stroke-dasharray="3,2"' if a.status == "stopped" else "")
        )
        tip = html.escape(
            f"{a.atom} [plan {a.plan}, step {a.step}] {a.t0:.2f}-{t1:.2f} s, {a.status}"
            + (f" — {a.why}" if a.why else "")
        )
        out.append(
            f'<rect x="{x:.1f}" y="{y}" width="{w:.1f}" height="{lane_h - 10}" fill="{colour}"{stroke}><title>{tip}</title></rect>'
        )
        label = _bar_label(a.atom, w)
        if label:
            out.append(f'<text x="{x + 2:.1f}" y="{y + 15}" font-size="9" fill="#fff">{html.escape(label)}</text>')
    for f in failures:
        x = left + f["time"] * sx
        out.append(
            f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{top + lane_h * len(ARMS)}" stroke="#d62728" stroke-width="2"><title>{html.escape(f["message"])}</title></line>'
        )
    y_axis = top + lane_h * len(ARMS) + 12
    step = max(1, int(round(t_end / 10)))
    for k in range(0, int(t_end) + 1, step):
        x = left + k * sx
        out.append(
            f'<line x1="{x:.1f}" y1="{y_axis - 8}" x2="{x:.1f}" y2="{y_axis - 4}" stroke="#333"/><text x="{x - 4:.1f}" y="{y_axis + 6}">{k}</text>'
        )
    out.append(f'<text x="{left}" y="{y_axis + 24}">time (s), simulated</text></svg>')
    return "".join(out)


#: Width (px) of one character of the timeline's 9 px bar labels, with a margin.
_LABEL_CHAR_PX = 5.2


def _bar_label(atom: str, width_px: float) -> str:
    """The longest of "move ring red", "move red", "move" that fits a bar, or nothing:
    a label is never cut (the bar's tooltip has the whole action)."""
    name, _, rest = atom.partition("(")
    args = [x for x in rest.rstrip(")").split(",") if x and not x.startswith("psm")]
    for label in (" ".join([name, *args]), " ".join([name, *args[-1:]]), name):
        if len(label) * _LABEL_CHAR_PX + 4 <= width_px:
            return label
    return ""


def trajectory_figure(traj: dict, pegs: dict, failures: list) -> Any:
    """Matplotlib figure: top view of both tool tips over the board with the pegs, and
    x, y, z of each tip against time (commanded dashed, measured solid)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 6.5))
    ax = fig.add_subplot(1, 2, 1)
    ax.add_patch(plt.Rectangle((-0.1, -0.07), 0.2, 0.14, fill=False, ec="#888"))
    for p, (x, y) in pegs.items():
        ax.add_patch(plt.Circle((x, y), 0.002, color="grey" if p.startswith("grey") else p))
        ax.annotate(p, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
    t = traj.get("t", np.zeros(0))
    styles = {ARMS[0]: "tab:blue", ARMS[1]: "tab:orange"}
    for a in ARMS:
        m = traj.get(f"{a}_measured")
        if m is not None and len(m):
            ax.plot(m[:, 0], m[:, 1], color=styles[a], lw=1, label=f"{a} measured")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("tool tips, top view (world frame)")
    ax.legend(fontsize=7, loc="lower right")
    for k, name in enumerate("xyz"):
        axk = fig.add_subplot(3, 2, 2 * (k + 1))
        for a in ARMS:
            m, c = traj.get(f"{a}_measured"), traj.get(f"{a}_commanded")
            # measured wide and pale underneath, commanded thin, dark and dashed on top, so
            # the commanded line shows even where tracking is close
            if m is not None and len(m):
                axk.plot(t, m[:, k], color=styles[a], lw=2.5, alpha=0.45)
            if c is not None and len(c):
                axk.plot(t, c[:, k], color="black" if a == ARMS[0] else "saddlebrown", lw=0.8, ls=(0, (4, 2)))
        for f in failures:
            axk.axvline(f["time"], color="#d62728", lw=1)
        axk.set_ylabel(f"{name} (m)")
        if k == 2:
            axk.set_xlabel("time (s), simulated")
            from matplotlib.lines import Line2D

            axk.legend(
                handles=[
                    Line2D([], [], color=styles[ARMS[0]], lw=2.5, alpha=0.45, label=f"{ARMS[0]} measured"),
                    Line2D([], [], color="black", lw=0.8, ls=(0, (4, 2)), label=f"{ARMS[0]} commanded"),
                    Line2D([], [], color=styles[ARMS[1]], lw=2.5, alpha=0.45, label=f"{ARMS[1]} measured"),
                    Line2D([], [], color="saddlebrown", lw=0.8, ls=(0, (4, 2)), label=f"{ARMS[1]} commanded"),
                    Line2D([], [], color="#d62728", lw=1, label="failure"),
                ],
                fontsize=6,
                ncol=3,
                loc="upper center",
                bbox_to_anchor=(0.5, -0.55),
            )
    fig.tight_layout()
    return fig


def _table(rows: list[list[str]], head: list[str]) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def corrections_section(records: list[dict]) -> str:
    """The episode's ``correction`` events (:mod:`.corrections`): when, which arm and ring,
    what was measured and what was changed, in mm and deg."""
    rows = []
    for r in records:
        if r.get("event") != "correction":
            continue
        m, c = r.get("measured", {}), r.get("changed", {})
        if r.get("kind") == "online":
            measured = f"tool {m.get('offset_norm_mm')} mm off its kinematics ({m.get('frames')} frames, shaft fit RMS {m.get('shaft_rms_mm')} mm)"
            changed = f"goal moved {c.get('goal_shift_norm_mm')} mm {c.get('goal_shift_mm')}"
        else:
            measured = (
                f"{m.get('failed_attempts')} failed: jaw at {m.get('jaw_at_close_deg')} deg, ring moved "
                f"{m.get('ring_moved_mm')} mm, tool offset seen "
                f"{(m.get('tool_offset_seen') or {}).get('offset_norm_mm', 'none')} mm"
            )
            a0, a1 = c.get("grasp_angle_deg", [None, None])
            changed = (
                f"grasp angle {a0} -> {a1} deg, offset {c.get('offset_applied_mm')} mm, lowered "
                f"{c.get('lowered_mm')} mm; {c.get('command_difference_mm')} mm from every earlier command "
                f"(at least {c.get('min_command_difference_mm')})"
            )
        rows.append(
            [
                f"{r['t']:.2f}",
                html.escape(str(r.get("kind"))),
                html.escape(f"{r.get('arm')} / {r.get('ring')}"),
                html.escape(measured),
                html.escape(changed),
            ]
        )
    head = "<h2>Corrections</h2>"
    if not rows:
        return head + "<p>No correction.</p>"
    return head + _table(rows, ["t (s)", "kind", "arm / ring", "measured", "changed"])


def controls_section(records: list[dict]) -> str:
    """A person's requests from the live console (``control`` records, :mod:`.control`):
    who, when (wall clock and simulated time), what and what it did. Empty without any."""
    rows = [
        [
            html.escape(str(r.get("at_utc", ""))),
            f"{r['t']:.2f}",
            html.escape(str(r.get("who", ""))),
            html.escape(str(r.get("action", "")) + (f" {r['args']}" if r.get("args") else "")),
            html.escape(str(r.get("detail", ""))),
        ]
        for r in records
        if r.get("event") == "control"
    ]
    if not rows:
        return ""
    return "<h2>Console controls</h2>" + _table(rows, ["when (UTC)", "t (s)", "who", "action", "what it did"])


_FATE_WORDS = {
    "replanned": "caused a re-plan",
    "ended_episode": "ended the episode",
    "absorbed_online": "absorbed online",
    "unnoticed": "absorbed (no failure noticed)",
    "not_fired": "did not fire",
}


def faults_section(result: EpisodeResult) -> str:
    """The schedule, then every fault log entry (fired or not) with what the supervisor noticed
    next and whether it was absorbed or caused a re-plan, and a frame at each firing."""
    from .fault_summary import fault_fates

    esc = html.escape
    o = result.outcome
    fates = fault_fates(result.fault_log, o.failures, o.recoveries, result.records)
    rows = [
        [
            f"{f.time:.2f}",
            esc(f.kind),
            esc(f.detail),
            "yes" if f.fired else "no",
            esc(f.noticed) or "-",
            esc(_FATE_WORDS[f.outcome] + (f" (plan {f.plan})" if f.plan else "")),
        ]
        for f in fates
    ]
    out = (
        "<h2>Injected faults</h2>"
        + (
            _table([[esc(str(f))] for f in result.faults], ["fault (schedule)"])
            if result.faults
            else "<p>No fault was scheduled; those below were injected from the console (see Console controls).</p>"
        )
        + _table(
            rows, ["t (s)", "kind", "what the simulator did", "fired", "what the supervisor noticed next", "outcome"]
        )
    )
    if not fates:
        out += "<p>No fault was triggered.</p>"
    frames = result.fault_frames
    if frames:
        figs = "".join(
            f"<figure><img alt='fault {esc(k)} at {t:.2f} s' src='{_png(rgb)}'><figcaption>t = {t:.2f} s: "
            f"{esc(k)}: {esc(d)} (simulator's render at the firing)</figcaption></figure>"
            for t, k, d, rgb in frames[:12]
        )
        out += f"<div class='frames'>{figs}</div>"
    return out


def render_report(result: EpisodeResult) -> str:
    """The report's HTML text for an :class:`autosurg.execution.episode.EpisodeResult`."""
    o = result.outcome
    esc = html.escape
    verdict = "SUCCESS" if result.success else "FAILED"
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>autosurg run {esc(result.scenario)} ({esc(result.mode)})</title>",
        "<style>body{font-family:sans-serif;margin:20px;max-width:1100px}table{border-collapse:collapse;margin:6px 0}"
        "td,th{border:1px solid #ccc;padding:3px 6px;font-size:12px;vertical-align:top}th{background:#f3f3f3}"
        ".ok{color:#2a7d2a}.bad{color:#c62828}code{font-size:11px}img{max-width:100%}"
        ".frames{display:flex;flex-wrap:wrap;gap:8px}.frames figure{margin:0;width:540px}figcaption{font-size:11px}</style>",
        "</head><body>",
        f"<h1>Episode: scenario {esc(result.scenario)}, {esc(result.mode)} mode</h1>",
        f"<p id='verdict' class='{'ok' if result.success else 'bad'}'><b>{verdict}</b>: {esc(result.reason)}</p>",
        f"<p>Supervisor: {'success' if o.success else 'not successful'} ({esc(o.stop)}): {esc(o.reason)}. "
        f"Simulator's ground truth: {'success' if result.ground_truth_success else 'not successful'}: "
        f"{esc(result.ground_truth_reason)} "
        f"Simulated task time {o.task_time:.2f} s, wall time {result.wall_s:.1f} s, "
        f"{len(o.plans)} plan version(s), {len(o.failures)} failure(s), seed {result.seed}, "
        f"{o.frames} camera frames ({o.dropped_frames} dropped).</p>",
    ]
    parts.extend(calibration_section(result.calibration))
    s = result.safety
    parts.append(
        "<h2>Safety (measured over the run)</h2>"
        + _table(
            [
                [
                    "n/a" if s["min_tip_distance_mm"] is None else f"{s['min_tip_distance_mm']:.1f} mm",
                    str(s["joint_limit_violations"]),
                    str(len(s["peg_contacts"])),
                    f"{s['min_peg_clearance_mm']} mm",
                ]
            ],
            [
                "closest tool tips",
                "commands outside joint limits",
                "tool-peg contacts while moving",
                "closest tool-peg clearance",
            ],
        )
        + "<p style='font-size:11px'>Closest tool tips: the smallest distance between the two tool tips (unsafe below "
        f"{UNSAFE_TIP_DISTANCE * 1000:.0f} mm). Tool-peg contacts: times the moving instrument (shaft, wrist, jaws) touched a peg "
        f"(closer than {PEG_CONTACT * 1000:.1f} mm; the safe value is 0). Closest tool-peg clearance: the smallest gap "
        f"between the moving instrument and any peg, measured up to {CLEARANCE_RANGE * 1000:.0f} mm (blank when never "
        f"closer); the supervisor's grasp and placement poses keep at least {INSTRUMENT_PEG_CLEARANCE * 1000:.1f} mm, "
        "and the DMPs' peg potentials keep the paths away.</p>"
    )
    if result.faults or result.fault_log:  # scheduled, or injected from the console
        parts.append(faults_section(result))
    from .profile import rings_moved, time_profile

    prof, moved = time_profile(o), rings_moved(o)
    per_ring = f"{o.task_time / len(moved):.2f} s per ring moved ({len(moved)})" if moved else "no ring moved"
    kinds = ", ".join(f"{k} {v:.2f} s" for k, v in prof["actions_s"].items())
    parts.append(
        "<h2>Where the simulated time went</h2>"
        + _table(
            [
                [
                    f"{o.task_time:.2f} s, {per_ring}",
                    esc(kinds) or "none",
                    f"{prof['acting_s']:.2f} s",
                    f"{prof['idle_s']:.2f} s",
                    f"{prof['both_arms_acting_s']:.2f} s",
                    f"{prof['retreat_s']:.2f} s ({prof['retreat_overlap_s']:.2f} s beside the other arm's actions)",
                ]
            ],
            [
                "task",
                "planned actions by kind (summed over the arms)",
                "some action under way",
                "sensing, settling, planning",
                "both arms acting",
                "returns home in the background",
            ],
        )
    )
    bars = list(o.actions) + list(o.retreats)
    t_end = max([o.task_time] + [a.t1 for a in bars if math.isfinite(a.t1)])
    parts.append("<h2>Timeline</h2>" + timeline_svg(bars, o.failures, t_end))
    legend = " ".join(
        f"<span style='background:{c};color:#fff;padding:1px 4px'>{k}</span>" for k, c in KIND_COLOURS.items()
    )
    parts.append(f"<p style='font-size:11px'>{legend} — hover a bar for the action and why it was chosen.</p>")
    parts.append("<h2>Failures and recoveries</h2>")
    if o.failures:
        rows = [
            [f"{f['time']:.2f}", str(f["plan"]), esc(f["kind"]), f"<code>{esc(f['action'])}</code>", esc(f["message"])]
            for f in o.failures
        ]
        parts.append(_table(rows, ["t (s)", "plan", "kind", "action", "what SA noticed"]))
        parts.append(
            _table(
                [[f"{r['t']:.2f}", esc(r["after"]), esc(r["did"]), str(r["new_plan"])] for r in o.recoveries],
                ["t (s)", "after", "recovery", "new plan version"],
            )
        )
    else:
        fired = sum(1 for r in result.fault_log if r["fired"])
        parts.append(
            "<p>No failure."
            + (
                f" {fired} injected fault(s) fired and were absorbed without one: see Injected faults.</p>"
                if fired
                else "</p>"
            )
        )
    parts.append(corrections_section(result.records))
    parts.append(controls_section(result.records))
    parts.append("<h2>Plan versions</h2>")
    for p in o.plans:
        acts = (
            "<br>".join(f"{a['step']}: <code>{esc(a['atom'])}</code>" for a in p["actions"])
            or "(empty: the goal holds)"
        )
        expl = "<br>".join(esc(x) for x in p["explanation"])
        facts = " ".join(f"<code>{esc(x)}</code>" for x in p["facts"])
        what = (
            "goal reached, nothing left to do"
            if p["status"] == "plan" and not p["actions"]
            else f"{esc(p['status'])}, horizon {p['horizon']}"
        )
        parts.append(
            f"<h3>Plan {p['version']} at t = {p['t']:.2f} s: {what}, planned in {p['planning_s']} s</h3>"
            + (f"<p>Why this plan: {esc(p['reason'])}.</p>" if p.get("reason") else "")
            + _table([[facts, acts, expl]], ["sensed facts", "actions", "explanation"])
        )
    if o.snapshots:
        figs = "".join(
            f"<figure><img alt='camera frame at {t:.2f} s' src='{_png(rgb)}'><figcaption>t = {t:.2f} s: {esc(label)}</figcaption></figure>"
            for t, label, rgb in o.snapshots[:12]
        )
        parts.append(f"<h2>Camera frames at key moments</h2><div class='frames'>{figs}</div>")
    if len(o.trajectory.get("t", [])):
        import matplotlib.pyplot as plt

        pegs = result.pegs
        fig = trajectory_figure(o.trajectory, pegs, o.failures)
        parts.append(f"<h2>Executed trajectories</h2><img alt='trajectories' src='{_png(fig)}'>")
        plt.close(fig)
    rows = [
        [f"{a.t0:.2f}", f"{a.t1:.2f}", a.arm, f"<code>{esc(a.atom)}</code>", esc(a.status), esc(a.why)]
        for a in o.actions
    ]
    parts.append(
        "<h2>Actions, with the reason each was chosen</h2>"
        + _table(rows, ["start (s)", "end (s)", "arm", "action", "status", "why (planner)"])
    )
    parts.append("</body></html>")
    return "\n".join(parts)


def calibration_section(rec: dict | None) -> list[str]:
    """The report's "Calibration at start" section from the log's ``calibration`` record:
    what was measured and changed, then, apart, the simulator's ground truth."""
    if rec is None:
        return []
    esc = html.escape
    out = ["<h2>Calibration at start</h2>"]
    if not rec["accepted"]:
        out.append(
            f"<p class='bad'>Rejected after {rec.get('sim_time_s', 0):.1f} s: {esc(rec.get('reason', ''))} "
            "The episode stopped: nothing runs on an uncalibrated robot.</p>"
        )
    else:
        m, ch = rec["measured"], rec["changed"]
        cam = ch["camera_pose"]
        out.append(
            f"<p>{rec.get('sim_time_s', m['sim_time_s']):.1f} s simulated ({m['poses_visited']} poses, views "
            f"{esc(', '.join(f'{a} {n}' for a, n in m['views'].items()))}; board plane "
            f"{'found' if m['board_plane'] else 'not found'}); residual {m['residual_rms_mm']:.3f} mm RMS "
            f"(hand-eye initialisation {m['hand_eye_rms_mm']:.3f} mm). The camera pose moved {cam['moved_mm']:.2f} mm "
            f"and turned {cam['turned_deg']:.3f} deg from the nominal one; perception uses the calibrated pose.</p>"
        )
        rows = []
        for a, c in m["arms"].items():
            offs = ", ".join(f"{k} {v:+.3f}" for k, v in c["joint_offsets"].items())
            rows.append(
                [
                    a,
                    str(c["views"]),
                    f"{c['residual_rms_mm']:.3f} / {c['residual_max_mm']:.3f}",
                    esc(offs),
                    esc(", ".join(f"{v:+.2f}" for v in c["rcm_offset_mm"])),
                    f"{c['expected_tip_sd_mm']['max']:.3f} ({c['expected_tip_sd_vertical_mm']['max']:.3f} vertical)",
                ]
            )
        out.append(
            _table(
                rows,
                [
                    "arm",
                    "views",
                    "residual RMS / max (mm)",
                    "estimated joint offsets (applied)",
                    "remote-centre offset (mm, applied)",
                    "expected tip sd, worst (mm)",
                ],
            )
        )
    t = rec.get("truth")
    if t:
        cells = [f"nominal camera pose: {t['nominal_camera']['board_point_error_mm']:.2f} mm board-point error"]
        if "calibrated_camera" in t:
            cells.append(
                f"calibrated: {t['calibrated_camera']['board_point_error_mm']:.2f} mm "
                f"({t['calibrated_camera']['rotation_error_deg']:.3f} deg)"
            )
            for a, e in t.get("arms", {}).items():
                cells.append(
                    f"{a}: remote-centre error {', '.join(f'{v:+.2f}' for v in e['rcm_offset_error_mm'])} mm, "
                    f"hidden tip error {' / '.join(f'{v:.2f}' for v in e['hidden_static_tip_error_mm'])} mm (min / median / max)"
                )
        out.append(
            "<p style='font-size:11px'>Simulator ground truth (for this report only; the supervisor never "
            "reads it): " + esc("; ".join(cells)) + ".</p>"
        )
    return out


def write_report(result: EpisodeResult, path: str | Path) -> Path:
    """Write :func:`render_report` to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_report(result), encoding="utf-8")
    return path


__all__ = ["calibration_section", "render_report", "timeline_svg", "trajectory_figure", "write_report"]
