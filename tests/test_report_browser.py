"""The README's main command in a real browser: headless Chromium opens the report offline.

``make demo`` runs ``leadscrew report --out out/report`` on the default drive. Here the same
command writes a report, headless Chromium (the Debian package; ``.ci/run`` installs it) loads
it from a ``file://`` URL, takes a screenshot and dumps the DOM after the page's load event.
Each ``<img>`` of the report marks itself ``data-loaded="1"`` when it decodes and ``"0"`` when
it fails (:mod:`leadscrew.report.html`), so the dumped DOM says whether every figure
rendered; a copy of the page with one image corrupted checks that a failure is seen.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from leadscrew.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium is not installed (Debian: apt-get install -y chromium; .ci/run does it)")

#: The page is about 6000 CSS pixels tall at this width; the window holds all of it.
WINDOW = (1280, 7200)


def chromium(profile: Path, *args: str) -> subprocess.CompletedProcess:
    """Run headless Chromium (flags for root in a container, no network, no first-run work)."""
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--hide-scrollbars", f"--user-data-dir={profile}"]
    return subprocess.run([CHROMIUM, *flags, *args], capture_output=True, text=True, timeout=60)


def image_states(profile: Path, page: Path) -> tuple[list[str], str]:
    """``data-loaded`` of every <img> after the load event, and the <body> tag, from the dumped DOM."""
    proc = chromium(profile, "--virtual-time-budget=10000", "--dump-dom", page.as_uri())
    assert proc.returncode == 0, proc.stderr[-2000:]
    imgs = re.findall(r"<img\b[^>]*>", proc.stdout)
    states = [m.group(1) if (m := re.search(r'data-loaded="([01])"', tag)) else "missing" for tag in imgs]
    body = re.search(r"<body\b[^>]*>", proc.stdout).group(0)
    return states, body


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    start = time.perf_counter()
    assert main(["report", "--out", str(out)]) == 0  # the README's main command, default drive
    wall = time.perf_counter() - start
    assert wall < 60, f"leadscrew report took {wall:.1f} s; the issue asks for under a minute"
    return out


def test_every_image_loads(report_dir, tmp_path):
    states, body = image_states(tmp_path / "profile", report_dir / "report.html")
    assert states == ["1"] * 4  # loci, stability map, stick-slip run, damper sizing
    assert 'data-images-checked="1"' in body  # the page's load handler ran


def test_a_broken_image_is_detected(report_dir, tmp_path):
    # the same page with the payload of its second image corrupted: the check must see it
    text = (report_dir / "report.html").read_text()
    uris = re.findall(r'src="(data:image/png;base64,[^"]+)"', text)
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace(uris[1], "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAAB"))
    states, _ = image_states(tmp_path / "profile", broken)
    assert states == ["1", "0", "1", "1"]


def test_screenshot_shows_the_figures(report_dir, tmp_path):
    from PIL import Image

    shot = tmp_path / "report.png"
    proc = chromium(tmp_path / "profile", f"--screenshot={shot}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
                    (report_dir / "report.html").as_uri())
    assert proc.returncode == 0 and shot.exists(), proc.stderr[-2000:]
    shutil.copy(shot, report_dir / "screenshot.png")  # kept beside the report for a look
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert img.shape == (WINDOW[1], WINDOW[0], 3)

    def pixels(rgb, tol=12):
        return int(np.all(np.abs(img - np.array(rgb)) <= tol, axis=-1).sum())

    # matplotlib's C0 blue and C1 orange (the eigenvalue branches), the gold design star and the
    # red of the answer box: each appears only if its figure or block was painted
    assert pixels((31, 119, 180)) > 5000  # measured 17416
    assert pixels((255, 127, 14)) > 500  # 1691
    assert pixels((255, 215, 0)) > 80  # 272
    assert pixels((207, 34, 46)) > 2000  # 5886: the border of the "unstable" answer box
    # the white page (main column) ends inside the window: nothing of the report is cut off
    white = np.flatnonzero(np.all(img[:, 60] == 255, axis=-1))
    assert 4000 < white.max() < WINDOW[1] - 20
