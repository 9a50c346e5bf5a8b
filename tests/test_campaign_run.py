"""Real campaigns (a few one-ring episodes at the dvrk profile, the ring held at the start,
one random disturbance; the oracle sensor and no calibration keep them to seconds, and the
campaign machinery is what is tested here): the
local pool writes results, plans, summary and report; a replay gives the same episode; a
campaign killed with SIGKILL resumes with no episode lost or doubled; a real local Ray
cluster runs the same episodes to the same traces."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from autosurg.campaign import ResultsStore, load_spec, plan_episode
from autosurg.campaign.kill import complete_lines, kill_campaign
from autosurg.cli import app

SRC = Path(__file__).resolve().parents[1] / "src"
SPEC = {
    "name": "tiny",
    "episodes": 2,
    "seed": 1,
    "scenarios": {"random": {"min_rings": 1, "max_rings": 1, "weights": {"hand": 1.0}}},
    "profiles": ["dvrk"],
    "faults": {"mix": "random", "per_episode": [1, 1]},
    "sensor": "oracle",
    "calibrate": False,
    "reports": "all",
}


def _spec_file(path: Path, **kw) -> Path:
    path.write_text(yaml.safe_dump({**SPEC, **kw}))
    return path


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(SRC), "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("campaign")
    spec = _spec_file(d / "tiny.yaml")
    res = CliRunner().invoke(app, ["campaign", str(spec), "--out", str(d / "out"), "--workers", "2", "--json"])
    return d, res


def _records(out: Path) -> dict[int, dict]:
    return ResultsStore(out / "results.jsonl").load()


def test_local_campaign_writes_results_plans_summary_and_report(local_run):
    d, res = local_run
    out = d / "out"
    assert res.exit_code in (0, 1), res.output
    recs = _records(out)
    assert sorted(recs) == [0, 1] and (out / "results.jsonl").read_text().count("\n") == 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 2 and summary["succeeded"] == sum(r["success"] for r in recs.values())
    assert summary["success_rate"] == summary["succeeded"] / 2 and len(summary["success_interval"]) == 2
    assert json.loads(res.output.strip().splitlines()[-1])["episodes"] == 2  # --json: the summary on stdout
    spec = load_spec(str(d / "tiny.yaml"))
    for i, r in recs.items():
        # the plan written for the episode is the one the master seed derives, and the record says what ran
        assert (out / "episodes" / str(i) / "episode.yaml").read_text() == plan_episode(spec, i).to_yaml()
        assert r["episode_seed"] == plan_episode(spec, i).episode_seed and r["realism"] == "dvrk"
        assert r["report"] == f"episodes/{i}/report.html" and (out / r["report"]).stat().st_size > 1000
        assert r["trace_sha256"] and r["sim_time_s"] > 0 and r["planning_s"]
        # the fault the plan scheduled is the one the simulator's log knows about
        assert {f["kind"] for f in r["fault_log"]} <= {f["kind"] for f in r["faults"]}
    page = (out / "report.html").read_text()
    assert "Campaign tiny" in page and "Per fault kind" in page


def test_replay_gives_the_same_episode(local_run):
    d, _ = local_run
    out = d / "out"
    rec = _records(out)[1]
    res = CliRunner().invoke(
        app, ["run", "--replay", str(out / "episodes" / "1"), "--out", str(d / "replay"), "--json"]
    )
    assert res.exit_code == (0 if rec["success"] else 1), res.output
    got = json.loads(res.output.strip().splitlines()[0])
    assert got["replay_of"] == {"campaign": "tiny", "index": 1, "recorded": True, "same_trace": True}
    for key in ("success", "task_time_s", "replans", "fault_log", "rings_moved", "trace_sha256"):
        assert got[key] == rec[key], key
    assert (d / "replay" / "report.html").is_file()


def test_a_campaign_killed_with_sigkill_resumes_without_losing_or_doubling(tmp_path):
    spec = _spec_file(
        tmp_path / "k.yaml", episodes=3, seed=2, reports="none", faults={"mix": "random", "per_episode": [0, 0]}
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "autosurg.cli", "campaign", str(spec), "--out", str(out), "--workers", "2"]
    results = out / "results.jsonl"
    # killed once the first result is recorded (the second episode then runs or is about to)
    kill = kill_campaign(cmd, _env(), until=lambda: len(complete_lines(results)) >= 1, timeout=400, poll=0.2)
    assert not kill.finished, "the campaign ended before it could be killed"
    before = results.read_bytes()
    first = _records(out)
    assert 1 <= len(first) < 3
    # the workers notice their campaign is gone and end (no orphan keeps running an episode)
    assert kill.workers and not kill.orphans, f"worker processes {kill.orphans} outlived the killed campaign"
    # a fresh start into the same directory is refused; --resume continues
    res = CliRunner().invoke(app, ["campaign", str(spec), "--out", str(out)])
    assert res.exit_code == 2 and "--resume" in res.output
    res = subprocess.run(cmd + ["--resume"], env=_env(), capture_output=True, text=True, timeout=600)
    assert res.returncode in (0, 1), res.stderr[-2000:]
    after = results.read_bytes()
    assert after.startswith(before)  # append-only: what was recorded is kept byte for byte
    recs = _records(out)
    assert sorted(recs) == [0, 1, 2] and after.count(b"\n") == 3
    assert {i: recs[i] for i in first} == first
    assert json.loads((out / "summary.json").read_text())["episodes"] == 3
    # resuming a finished campaign runs nothing and changes nothing
    res = subprocess.run(cmd + ["--resume"], env=_env(), capture_output=True, text=True, timeout=120)
    assert res.returncode in (0, 1) and results.read_bytes() == after


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop_group(pgid: int) -> None:
    """End every process a ``ray start`` started: they are all in its process group."""
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 2.0)):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return
        time.sleep(wait)


@pytest.fixture
def ray_cluster(tmp_path):
    ray_bin = Path(sys.executable).parent / "ray"
    if not ray_bin.is_file():
        pytest.fail("the ray CLI is missing: pip install 'autosurg[campaign]' (make setup installs it)")
    # Ray resolves 127.0.0.1 to the host's address and its servers listen on every interface,
    # so the test cluster takes a fresh random token (Ray's token authentication)
    env = {**_env(), "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(16)}
    temp = Path("/tmp") / f"ray-test-{secrets.token_hex(4)}"  # a short path: Ray's socket names must fit
    pgids, log = [], ""
    try:
        # a head node must register within Ray's fixed 30 s; on a loaded host it may not: try again
        for _ in range(3):
            port = _free_port()
            starter = subprocess.Popen(
                [
                    str(ray_bin),
                    "start",
                    "--head",
                    "--node-ip-address=127.0.0.1",
                    f"--port={port}",
                    "--num-cpus=2",
                    "--include-dashboard=false",
                    "--disable-usage-stats",
                    f"--temp-dir={temp}",
                ],
                env=env,
                start_new_session=True,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            pgids.append(starter.pid)
            log, _ = starter.communicate(timeout=180)
            if starter.returncode == 0:
                break
            _stop_group(starter.pid)
        else:
            pytest.fail(f"ray start failed three times: {log[-1500:]}")
        yield f"127.0.0.1:{port}", env
    finally:
        for pgid in pgids:
            _stop_group(pgid)
        shutil.rmtree(temp, ignore_errors=True)


def test_a_real_local_ray_cluster_runs_the_same_episodes(ray_cluster, local_run, tmp_path):
    address, env = ray_cluster
    d, _ = local_run
    out = tmp_path / "ray-out"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "autosurg.cli",
            "campaign",
            str(d / "tiny.yaml"),
            "--out",
            str(out),
            "--ray",
            address,
            "--json",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode in (0, 1), res.stderr[-3000:]
    local, ray = _records(d / "out"), _records(out)
    assert sorted(ray) == [0, 1]
    # the project shipped as the runtime environment runs the episodes exactly as the local pool did
    assert {i: r["trace_sha256"] for i, r in ray.items()} == {i: r["trace_sha256"] for i, r in local.items()}
    # the files an episode wrote on its node came back with the record
    for i in ray:
        assert (out / "episodes" / str(i) / "episode.jsonl").stat().st_size > 0
        assert (out / "episodes" / str(i) / "report.html").is_file()
    assert json.loads(res.stdout.strip().splitlines()[-1])["episodes"] == 2


def test_an_unreachable_ray_cluster_is_bad_input_and_writes_nothing(tmp_path):
    spec = _spec_file(tmp_path / "t.yaml")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "autosurg.cli",
            "campaign",
            str(spec),
            "--out",
            str(tmp_path / "o"),
            "--ray",
            f"127.0.0.1:{_free_port()}",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 2 and "no Ray cluster could be reached" in res.stderr, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and not (tmp_path / "o").exists()
