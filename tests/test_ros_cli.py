"""``autosurg sim-node`` and ``autosurg run --ros``: bad input exits 2 with one sentence before
any work; no ROS master exits 1 saying so."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from autosurg.cli import app


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "a", "--record", "x.bag"], "--camera-topics and --record need --ros"),
        (["run", "a", "--ros", "--camera-topics", "colour=/x"], "--camera-topics: expected color=/TOPIC"),
        (["run", "a", "--ros", "--camera-topics", "depth=nolead"], "'depth=nolead'"),
        (["run", "a", "--ros", "--oracle"], "--oracle needs the in-process simulator"),
        (["run", "a", "--ros", "--faults", "slip@grasp"], "faults belong to the robot side"),
        (
            ["run", "a", "--ros", "--record", "/nonexistent/dir/x.bag"],
            "--record: /nonexistent/dir/x.bag is not a file in an existing directory",
        ),
        (["sim-node", "a", "--camera-period", "-1"], "--camera-period must be a non-negative"),
        (["sim-node", "a", "--duration", "0"], "--duration must be a positive"),
        (["sim-node", "nosuchscenario"], "nosuchscenario"),
        (["sim-node", "a", "--faults", "wobble@1"], "wobble"),
    ],
)
def test_bad_input_exits_2_with_one_sentence(args, needle):
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output


def test_no_master_exits_1_naming_the_uri(monkeypatch):
    from autosurg.ros import ros_available
    from autosurg.ros.master import free_port

    uri = f"http://127.0.0.1:{free_port()}"  # nobody listens there
    monkeypatch.setenv("ROS_MASTER_URI", uri)
    r = CliRunner().invoke(app, ["run", "a", "--ros"])
    if ros_available():  # without the ROS packages: exit 2 naming them, before the master
        assert r.exit_code == 2 and "make ros" in r.output
        return
    assert (
        r.exit_code == 1
        and f"no ROS master answers at ROS_MASTER_URI={uri}" in r.output
        and "Traceback" not in r.output
    )
