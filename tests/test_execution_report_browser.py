"""The episode report opens in a real headless browser (Debian's Chromium, installed by the
Makefile): every embedded image decodes and the timeline renders."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
from typer.testing import CliRunner

from autosurg.cli import app

ONE_RING = """\
rings:
  blue: {base: [-0.045, -0.02]}
"""
PROBE = """<script>window.addEventListener('load', () => {
  const imgs = [...document.images];
  document.title = 'decoded ' + imgs.filter(i => i.complete && i.naturalWidth > 0).length + ' of ' + imgs.length
    + ' rects ' + document.querySelectorAll('svg rect').length;
});</script>"""


def _chromium(*args: str, timeout: float = 90) -> subprocess.CompletedProcess:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "Chromium is missing: `make test` installs Debian's chromium package"
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ]
    return subprocess.run([exe, *flags, *args], capture_output=True, text=True, timeout=timeout)


def test_report_loads_in_headless_chromium(tmp_path):
    scenario = tmp_path / "one.yaml"
    scenario.write_text(ONE_RING)
    out = tmp_path / "out"
    res = CliRunner().invoke(
        app, ["run", str(scenario), "--oracle", "--realism", "ideal", "--out", str(out), "--seed", "1"]
    )
    assert res.exit_code == 0, res.output
    probe = tmp_path / "probe.html"
    probe.write_text((out / "report.html").read_text().replace("</body>", PROBE + "</body>"))
    profile = tmp_path / "profile"
    dom = _chromium(f"--user-data-dir={profile}", "--virtual-time-budget=5000", "--dump-dom", probe.as_uri())
    title = re.search(r"<title>(.*?)</title>", dom.stdout)
    assert title, dom.stderr[-500:]
    m = re.fullmatch(r"decoded (\d+) of (\d+) rects (\d+)", title.group(1))
    assert m, title.group(1)
    decoded, images, rects = map(int, m.groups())
    assert images >= 2 and decoded == images and rects >= 4
    shot = tmp_path / "shot.png"
    _chromium(
        f"--user-data-dir={profile}", "--window-size=1200,1600", f"--screenshot={shot}", (out / "report.html").as_uri()
    )
    import cv2

    img = cv2.imread(str(shot))
    assert img is not None and img.shape[:2] == (1600, 1200)
    # not a blank page: text, tables and the coloured timeline bars
    assert (img < 200).any(axis=2).mean() > 0.01 and len(np.unique(img.reshape(-1, 3), axis=0)) > 50
