"""Demonstration files, the JIGSAWS reader, the synthetic protocol, the gesture library and the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from autosurg.cli import app
from autosurg.motion import (
    CartesianDMP,
    Demonstration,
    GestureLibrary,
    generate_demonstrations,
    gesture_of_action,
    load_demonstration,
    load_demonstrations,
    load_jigsaws_kinematics,
    save_demonstration,
)
from autosurg.world import InputError, Pose
from autosurg.world.rotations import matrix_to_quaternion, quaternion_to_matrix
from autosurg.world.scene import BOARD_SIZE, PEG_HEIGHT


@pytest.fixture(scope="module")
def demos() -> list[Demonstration]:
    return generate_demonstrations(seed=11)


def _demo(n: int = 50) -> Demonstration:
    t = np.linspace(0, 1, n) + 100.0
    p = np.column_stack([np.linspace(0, 0.05, n), np.sin(np.linspace(0, 3, n)) * 0.01, np.linspace(0.01, 0.03, n)])
    ang = np.linspace(0, 1, n)
    q = np.column_stack([np.cos(ang / 2), np.sin(ang / 2), 0 * ang, 0 * ang])
    return Demonstration(t, p, q, np.linspace(0, 0.8, n), meta={"gesture": "move_ring", "user": "u", "trial": 1})


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_writer_and_loader_round_trip(tmp_path: Path, suffix: str) -> None:
    d = _demo()
    back = load_demonstration(save_demonstration(d, tmp_path / f"a{suffix}"))
    for k in ("timestamps", "position", "quaternion", "jaw"):
        assert np.allclose(getattr(back, k), getattr(d, k), rtol=1e-8, atol=1e-10)
    assert back.gesture == "move_ring" and back.meta["trial"] == 1


def test_loader_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError):
        load_demonstration(tmp_path / "missing.npz")
    (tmp_path / "bad.csv").write_text("not a demo\n")
    with pytest.raises(InputError):
        load_demonstration(tmp_path / "bad.csv")
    with pytest.raises(InputError):
        load_demonstrations(tmp_path / "nowhere")
    with pytest.raises(InputError):
        Demonstration(np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 4)), np.zeros(3))  # zero quaternions


def test_jigsaws_layout(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    n = 12
    data = rng.normal(size=(n, 76))
    Rl = [quaternion_to_matrix(q / np.linalg.norm(q)) for q in rng.normal(size=(n, 4))]
    Rr = [quaternion_to_matrix(q / np.linalg.norm(q)) for q in rng.normal(size=(n, 4))]
    data[:, 41:50] = np.array(Rl).reshape(n, 9)  # 1-based columns 42-50
    data[:, 60:69] = np.array(Rr).reshape(n, 9)  # 61-69
    path = tmp_path / "Suturing_B001.txt"
    np.savetxt(path, data, fmt="%.8f")
    left = load_jigsaws_kinematics(path, "left")
    right = load_jigsaws_kinematics(path, "right")
    assert np.allclose(left.position, data[:, 38:41], atol=1e-7)  # 39-41
    assert np.allclose(left.jaw, data[:, 56], atol=1e-7)  # 57
    assert np.allclose(right.position, data[:, 57:60], atol=1e-7)  # 58-60
    assert np.allclose(right.jaw, data[:, 75], atol=1e-7)  # 76
    assert np.allclose(quaternion_to_matrix(left.quaternion), np.array(Rl), atol=1e-6)
    assert np.allclose(quaternion_to_matrix(right.quaternion), np.array(Rr), atol=1e-6)
    assert np.allclose(left.timestamps, np.arange(n) / 30.0)
    np.savetxt(tmp_path / "short.txt", data[:, :70])
    with pytest.raises(InputError):
        load_jigsaws_kinematics(tmp_path / "short.txt")


def test_matrix_to_quat_inverse() -> None:
    rng = np.random.default_rng(4)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q2 = matrix_to_quaternion(quaternion_to_matrix(q))
    assert np.allclose(np.abs(np.sum(q * q2, axis=1)), 1.0)


def test_synthetic_protocol(demos: list[Demonstration]) -> None:
    counts: dict[str | None, int] = {}
    for d in demos:
        counts[d.gesture] = counts.get(d.gesture, 0) + 1
    assert counts == {"move_ring": 120, "move_peg": 60, "move_center": 60}
    assert {d.meta["user"] for d in demos} == {"expert", "intermediate", "novice"}
    for d in demos:
        p = d.position
        assert np.all(np.abs(p[:, 0]) < BOARD_SIZE[0] / 2 + 0.01) and np.all(p[:, 2] > -0.001)
        # each reach lifts over the pegs
        assert p[:, 2].max() > PEG_HEIGHT
        dt = np.diff(d.timestamps)
        assert np.all(dt > 0) and 0.003 < np.median(dt) < 0.007  # ~200 Hz with jitter
        assert np.allclose(np.linalg.norm(d.quaternion, axis=1), 1.0)
    # PSM1 works on x < 0 when it places rings on its own side
    for d in demos:
        if d.gesture == "move_peg":
            assert np.sign(d.position[-1, 0]) == (-1 if d.meta["arm"] == "psm1" else 1)
    # tremor: the 8-12 Hz band carries about 0.1 mm
    d = demos[0]
    t = np.linspace(d.timestamps[0], d.timestamps[-1], 512)
    x = np.interp(t, d.timestamps, d.position[:, 0])
    spec = np.abs(np.fft.rfft(x - np.polyval(np.polyfit(t, x, 7), t)))
    f = np.fft.rfftfreq(t.size, t[1] - t[0])
    assert spec[(f > 8) & (f < 12)].max() > 3 * np.median(spec[f > 20])
    again = generate_demonstrations(seed=11)
    assert np.array_equal(again[5].position, demos[5].position)  # seeded


def test_library_round_trip_and_reproduction(tmp_path: Path, demos: list[Demonstration]) -> None:
    lib = GestureLibrary.from_demonstrations(demos)
    assert lib.names() == ["move_ring", "move_peg", "move_center"]
    path = lib.save(tmp_path / "g.npz")
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["metadata"]))
    assert meta["gestures"]["move_ring"]["info"]["n_demos"] == 120
    back = GestureLibrary.load(path)
    for name in lib.names():
        assert np.array_equal(back[name].wp, lib[name].wp) and back[name].config == lib[name].config
    assert back.for_action("move(psm1,ring,red)") is back["move_ring"]
    assert gesture_of_action("move(psm2,center)") == "move_center"
    with pytest.raises(InputError):
        gesture_of_action("grasp(psm1,ring,red)")
    d = next(x for x in demos if x.gesture == "move_peg")
    own = CartesianDMP().learn(d)
    tr = own.open_loop(
        Pose(d.position[0], d.quaternion[0]),
        Pose(d.position[-1], d.quaternion[-1]),
        tau=d.duration,
        duration=d.duration,
    )
    p = np.stack([np.interp(d.timestamps - d.timestamps[0], tr.t, tr.position[:, k]) for k in range(3)], 1)
    assert np.mean(np.linalg.norm(p - d.position, axis=1)) < 1e-3


def test_cli_generate_and_learn(tmp_path: Path) -> None:
    runner = CliRunner()
    out = tmp_path / "demos"
    r = runner.invoke(app, ["demos", "generate", "--out", str(out), "--seed", "2"])
    assert r.exit_code == 0, r.output
    assert len(list(out.rglob("*.npz"))) == 240 and (out / "manifest.json").is_file()
    r = runner.invoke(app, ["learn", str(out), "--out", str(tmp_path / "g.npz"), "--plot", str(tmp_path / "fig.png")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "fig.png").stat().st_size > 10000
    assert set(GestureLibrary.load(tmp_path / "g.npz").names()) == {"move_ring", "move_peg", "move_center"}
    r = runner.invoke(app, ["learn", str(tmp_path / "nope"), "--out", str(tmp_path / "g.npz")])
    assert r.exit_code == 2 and "Traceback" not in r.output
    r = runner.invoke(app, ["learn", str(out), "--out", str(tmp_path / "g.txt")])
    assert r.exit_code == 2


def test_the_learning_figure_labels_every_axis_and_shows_orientation_and_timing() -> None:
    import matplotlib.pyplot as plt

    from autosurg.cli.motion import learning_figure
    from autosurg.motion import GestureLibrary, generate_demonstrations

    demos = generate_demonstrations(seed=2)[::6]  # every gesture, fewer demonstrations
    lib = GestureLibrary.from_demonstrations(demos)
    fig = learning_figure(lib, demos)
    try:
        assert len(fig.axes) == 5 * len(lib.names())  # 4 panels and the jaw's twin axis per gesture
        twins = [a for a in fig.axes if a.get_ylabel().startswith("jaw angle")]
        assert len(twins) == len(lib.names())
        assert all(a.get_xlabel() and a.get_ylabel() for a in fig.axes if a not in twins)
        titles = [a.get_title() for a in fig.axes]
        assert sum("orientation" in t for t in titles) == len(lib.names())
        assert sum(t.startswith("timing") for t in titles) == len(lib.names())
    finally:
        plt.close(fig)
