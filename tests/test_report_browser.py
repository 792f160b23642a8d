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

#: The page is about 8700 CSS pixels tall at this width; the window holds all of it.
WINDOW = (1280, 10000)


def chromium(profile: Path, *args: str) -> subprocess.CompletedProcess:
    """Run headless Chromium (flags for root in a container, no network, no first-run work)."""
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--hide-scrollbars", f"--user-data-dir={profile}"]
    return subprocess.run([CHROMIUM, *flags, *args], capture_output=True, text=True, timeout=60)


def image_states(profile: Path, page: Path, *args: str) -> tuple[list[str], str]:
    """``data-loaded`` of every <img> after the load event, and the <body> tag, from the dumped DOM."""
    proc = chromium(profile, *args, "--virtual-time-budget=10000", "--dump-dom", page.as_uri())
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
    assert states == ["1"] * 5  # loci, stability map, stick-slip run, contact force, damper sizing
    assert 'data-images-checked="1"' in body  # the page's load handler ran


def test_a_broken_image_is_detected(report_dir, tmp_path):
    # the same page with the payload of its second image corrupted: the check must see it
    text = (report_dir / "report.html").read_text()
    uris = re.findall(r'src="(data:image/png;base64,[^"]+)"', text)
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace(uris[1], "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAAB"))
    states, _ = image_states(tmp_path / "profile", broken)
    assert states == ["1", "0", "1", "1", "1"]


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
    assert 6000 < white.max() < WINDOW[1] - 20


#: A phone: 390 CSS pixels wide (an iPhone 12-15 in portrait).
PHONE = (390, 2400)


def test_phone_layout_does_not_widen_the_page(report_dir, tmp_path):
    # Headless Chromium lays a --dump-dom page out at least 500 px wide, so the report is opened in a
    # 390 px iframe of a wrapper page, which copies what the report's script records (html._SCRIPT):
    # its own scroll width, its window's width, how many table boxes scroll sideways. Before the fix
    # the tables widened the page to about 800 px.
    wrapper = report_dir / "phone.html"
    wrapper.write_text(
        f'<!DOCTYPE html><html><body style="margin:0"><iframe id="f" src="report.html" width="{PHONE[0]}" '
        f'height="{PHONE[1]}" style="border:0"></iframe><script>'
        'document.getElementById("f").addEventListener("load", function () {'
        ' var b = this.contentDocument.body;'
        ' setTimeout(function () {'
        '  for (var k in b.dataset) { document.body.dataset[k] = b.dataset[k]; } }, 500);'
        "});</script></body></html>")
    proc = chromium(tmp_path / "profile", "--allow-file-access-from-files", "--virtual-time-budget=15000",
                    "--dump-dom", wrapper.as_uri())
    assert proc.returncode == 0, proc.stderr[-2000:]
    body = re.search(r"<body\b[^>]*>", proc.stdout).group(0)
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body))
    assert attrs.get("images-checked") == "1", body
    assert int(attrs["window-width"]) == PHONE[0]
    assert int(attrs["page-width"]) <= PHONE[0]
    assert int(attrs["scrolling-tables"]) >= 3  # the wide tables scroll inside their box instead
    # and a screenshot at phone width: the page's white column spans the screen, nothing sticks out
    from PIL import Image

    shot = tmp_path / "phone.png"
    proc = chromium(tmp_path / "profile", f"--screenshot={shot}", f"--window-size={PHONE[0]},{PHONE[1]}",
                    (report_dir / "report.html").as_uri())
    assert proc.returncode == 0 and shot.exists(), proc.stderr[-2000:]
    shutil.copy(shot, report_dir / "screenshot_phone.png")
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert img.shape[1] == PHONE[0]
    red = np.all(np.abs(img - np.array((207, 34, 46))) <= 12, axis=-1)
    assert red[:, :40].sum() > 500  # the answer box's red border is on screen at the left edge


def test_figures_open_full_size_on_tap(report_dir):
    text = (report_dir / "report.html").read_text()
    assert "figure.full { position: fixed;" in text and "figure.full img { max-width: none;" in text
    assert 'fig.addEventListener("click", function () { fig.classList.toggle("full"); });' in text
    assert len(re.findall(r"<figure>", text)) == 5


def test_every_line_and_colour_of_the_figures_has_a_key():
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D

    from leadscrew import get_model
    from leadscrew.plotting.report import report_figures
    from leadscrew.report import design_report

    rep = design_report(get_model("threads"), t_end=2.5, discard=2.0)
    figs = report_figures(rep)
    for name in ("loci", "simulation", "contact"):
        for ax in figs[name].figure.axes:
            legend = ax.get_legend()
            if legend is None:
                continue
            keyed = {t.get_text() for t in legend.get_texts()}
            for line in ax.get_lines():
                label = line.get_label()
                if not label.startswith("_"):
                    assert label in keyed, (name, label)
    # loci: one colour per mode number in all four panels, and the dashed boundary and design keyed
    loci = figs["loci"].figure.axes
    for ax in loci[:2]:
        keyed = [t.get_text() for t in ax.get_legend().get_texts()]
        assert keyed[:3] == ["mode 1", "mode 2", "design"] and "stability boundary" in keyed
        assert "unstable" in keyed
    colours = {}
    for ax in loci[:2]:
        legend = ax.get_legend()
        for handle, text in zip(legend.legend_handles, legend.get_texts(), strict=True):
            if text.get_text().startswith("mode"):
                colours.setdefault(text.get_text(), set()).add(handle.get_color())
    assert all(len(c) == 1 for c in colours.values()) and colours["mode 1"] != colours["mode 2"]
    # the map keys its boundary, the self-locking line and the design, each once
    keyed = [t.get_text() for t in figs["map"].figure.axes[0].get_legend().get_texts()]
    design = "design point (kc = 2e+07, mu = 0.218)"
    assert keyed[-3:] == ["stability boundary", r"$\mu = \tan\lambda$", design]
    assert len(keyed) == len(set(keyed))  # each line keyed once
    # the contact figure shades N < 0 and keys it
    contact = figs["contact"].figure.axes[0]
    assert any(isinstance(c, PolyCollection) for c in contact.collections)
    assert "N < 0: other flank" in {t.get_text() for t in contact.get_legend().get_texts()}
    # damper sizing: one colour scale for both panels, the worst-case stars inside the axes
    dmp = figs["damping"].figure.axes
    meshes = [a.collections[0] for a in dmp if a.collections and hasattr(a.collections[0], "norm")]
    assert len({(m.norm.vmin, m.norm.vmax) for m in meshes[:2]}) == 1
    for ax in dmp[:4]:
        for line in ax.get_lines():
            if isinstance(line, Line2D) and line.get_marker() == "*":
                (x,), (y,) = line.get_xdata(), line.get_ydata()
                (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
                assert x0 < x < x1 and y0 < y < y1
