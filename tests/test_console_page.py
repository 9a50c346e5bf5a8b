"""The console page's drawing in real headless Chromium, fed by a bare server (no episode):
frames that come faster than the page draws are counted as skipped and the latest is shown,
and the 3-D view is updated in place (the same shader programs and geometries frame after
frame), showing what the last frame sent.

A few seconds: no simulator, synthetic frames made with the console's own encoder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-background-networking"]
WAIT_MS = 120_000  # a hang guard on a shared host, not a timing assertion


def _payload(i: int, n_points: int, rng: np.random.Generator) -> dict:
    """Frame ``i``: ``n_points`` cloud points; ring red always, ring blue before frame 30 (then out of view)."""
    rings = {"red": (np.array([0.01 * (i % 5), -0.02, 0.002]), np.array([0.0, 0.0, 1.0]))}
    if i < 30:
        rings["blue"] = (np.array([-0.03, 0.01 * (i % 3), 0.002]), np.array([0.0, 0.6, 0.8]))
    return {
        "rgb": np.full((48, 64, 3), (i * 7) % 255, np.uint8),
        "K": None,  # no annotation: the page's drawing is under test, not the encoder's
        "T": None,
        "rings": rings,
        "tips": {"psm1": np.array([-0.02, 0.0, 0.03 + 0.001 * i]), "psm2": np.array([0.02, 0.0, 0.03])},
        "pegs": {"red": (0.03, 0.03), "grey1": (-0.03, 0.03)},
        "cloud": rng.uniform(-0.05, 0.05, (n_points, 3)),
        "cloud_rgb": rng.random((n_points, 3)),
        "wall": 0.0,
        "t": float(i),
        "label": "test",
    }


def test_page_draws_the_latest_frame_and_counts_the_skipped(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is a dev dependency (make setup)")
    from autosurg.console.schema import message
    from autosurg.console.server import ConsoleServer
    from autosurg.console.session import CLOUD_UNIT, encode_frame

    assert Path(CHROMIUM).exists(), "Chromium is missing: `make setup` installs Debian's chromium package"
    rng = np.random.default_rng(3)
    server = ConsoleServer(on_control=None, replay=True)
    url = server.start().url
    try:
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1100})
            page.goto(url)
            page.wait_for_function("consoleStats.connected && consoleStats.three !== 'loading'", timeout=WAIT_MS)
            assert page.evaluate("consoleStats.three") == "ok"
            # multisampling only where a GPU draws: SwiftShader (the tests' WebGL) is named as such
            assert "swiftshader" in page.evaluate("consoleStats.gl").lower()
            assert page.evaluate("consoleView.antialias()") is False
            # ---- one frame: drawn, its cloud as sent (int16 at CLOUD_UNIT), its rings and tips
            first = _payload(0, 3000, rng)
            server.publish(message("frame", encode_frame(first), t=0.0))
            page.wait_for_function("consoleStats.frames === 1", timeout=WAIT_MS)
            cloud = page.evaluate("consoleView.cloud(50)")
            assert cloud["count"] == 3000
            np.testing.assert_allclose(
                np.reshape(cloud["first"], (50, 3)), first["cloud"][:50], atol=CLOUD_UNIT / 2 + 1e-7
            )
            shown = page.evaluate("consoleView.objects()")
            assert (shown["rings"], shown["tips"], shown["pegs"]) == (4, 2, 2)  # 2 rings, each a torus and an arrow
            assert "frame at 0.00 s" in page.inner_text("#camera-info")
            programs, geometries = page.evaluate("consoleView.programs()"), page.evaluate("consoleView.geometries()")
            # ---- a burst of 30 frames at once, faster than animation frames: the page draws
            # the latest, and each of the others is counted, drawn or skipped, none lost
            burst = [_payload(i, 3000 if i < 30 else 2000, rng) for i in range(1, 31)]
            encoded = [(b["t"], encode_frame(b)) for b in burst]
            for t, d in encoded:
                server.publish(message("frame", d, t=t))
            page.wait_for_function("consoleStats.framesReceived === 31", timeout=WAIT_MS)
            page.wait_for_function("consoleStats.frames + consoleStats.framesSkipped === 31", timeout=WAIT_MS)
            st = page.evaluate("({f: consoleStats.frames, s: consoleStats.framesSkipped, r: consoleStats.renders})")
            assert st["s"] >= 1, st  # 30 frames of 70 kB sent at once do not each get an animation frame
            assert st["r"] <= st["f"] + 3, st  # the 3-D view drawn once per drawn frame (and at start)
            last = burst[-1]
            cloud = page.evaluate("consoleView.cloud(50)")
            assert cloud["count"] == 2000  # the last frame's points, not the capacity of the buffer
            np.testing.assert_allclose(
                np.reshape(cloud["first"], (50, 3)), last["cloud"][:50], atol=CLOUD_UNIT / 2 + 1e-7
            )
            shown = page.evaluate("consoleView.objects()")
            assert shown["rings"] == 2 * len(last["rings"]) == 2 and shown["tips"] == 2  # frame 30: red only
            assert "frame at 30.00 s" in page.inner_text("#camera-info")
            assert f"{st['s']} frames skipped" in page.inner_text("#camera-info")  # told on the page too
            # updated in place: the same shader programs (none compiled again) and geometries
            assert page.evaluate("consoleView.programs()") == programs
            assert page.evaluate("consoleView.geometries()") == geometries
            lat = page.evaluate("consoleStats.byKind.frame")
            assert len(lat) == st["f"]  # one event-to-screen figure per frame drawn
            browser.close()
    finally:
        server.stop()
