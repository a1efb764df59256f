"""The Figure 3 animation works in a static page without a kernel: a real browser shows a slider and a frame.

Skipped when chromium is absent (``apt-get install -y chromium``). With
``ERL_BUILT_PAGE`` set to a page of the built book (``.ci/run`` sets it to the
progression chapter after ``jupyter-book build``), that page is checked instead
of a page made here.
"""
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or (
    "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def chromium(*args, timeout=120):
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
                              capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    from erl_lite.figures.fig3 import progression_animation

    if os.environ.get("ERL_BUILT_PAGE"):
        return Path(os.environ["ERL_BUILT_PAGE"]).resolve()

    tmp = tmp_path_factory.mktemp("slider")
    old = {k: os.environ.get(k) for k in ("ERL_RUN_DIR", "ERL_PROCESSES")}
    os.environ.update(ERL_RUN_DIR=str(tmp / "runs"), ERL_PROCESSES="1")
    try:
        html = progression_animation("smoke")
    finally:
        for k, v in old.items():
            os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)
    path = tmp / "page.html"
    path.write_text(f"<!DOCTYPE html><html><head><meta charset='utf-8'></head><body>{html}</body></html>")
    return path


def test_browser_shows_the_slider_and_a_frame(page):
    dom = chromium("--virtual-time-budget=5000", "--dump-dom", page.as_uri()).stdout
    assert 'type="range"' in dom  # the slider
    # the animation's script has put a frame (a PNG data URI) into its <img> once the page ran
    start = dom.index('id="_anim_img')  # matplotlib's to_jshtml names its frame <img id="_anim_img...">
    img = dom[dom.rindex("<img", 0, start):]
    img = img[:img.index(">")]
    assert 'src="data:image/png;base64,' in img


def test_screenshot_is_not_blank(page, tmp_path):
    from matplotlib.image import imread

    shot = tmp_path / "shot.png"
    chromium(f"--screenshot={shot}", "--window-size=1200,900", "--virtual-time-budget=5000", page.as_uri())
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (900, 1200)
    # the frame is a scatter plot: many distinct colours and inked pixels, not a white page
    colours = np.unique((pixels.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    inked = (pixels.min(-1) < 0.9).mean()
    assert len(colours) > 500 and inked > 0.002
