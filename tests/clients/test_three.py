"""three.js reads the .glb: GLTFLoader in headless Chromium (Debian's, driven by Playwright) loads it, plays the
animation and renders it; the screenshots show a fish, and a different pose at a different time."""

import io
import os
import shutil
import threading
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
from clients_helpers import ROOT, missing_tool

from fishmotion import write_motion

CHROMIUM = os.environ.get("FISHMOTION_CHROMIUM", "/usr/bin/chromium")
# a quiet, offline headless browser; WebGL on the CPU through SwiftShader
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--no-first-run", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


class _Handler(SimpleHTTPRequestHandler):
    """Serves the repository (for node_modules/three), the test page at / and the fish at /fish.glb."""

    glb: Path = None

    def translate_path(self, path):
        path = path.split("?", 1)[0]
        if path == "/fish.glb":
            return str(self.glb)
        if path == "/":
            return str(Path(__file__).with_name("three_page.html"))
        return super().translate_path(path)

    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def browser_page(tmp_path_factory):
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing_tool("playwright not installed: pip install -e '.[test]'")
    if not Path(CHROMIUM).exists():
        missing_tool(f"no Chromium at {CHROMIUM}: apt-get install chromium")
    if not (ROOT / "node_modules" / "three").is_dir():
        missing_tool("three.js not installed: run `npm ci` in the repository root")
    if shutil.which("node") is None:
        missing_tool("node not installed")
    glb = tmp_path_factory.mktemp("three") / "burst.glb"
    write_motion("burst", glb, seconds=3.0, fps=30.0)
    handler = type("Handler", (_Handler,), {"glb": glb})
    server = ThreadingHTTPServer(("127.0.0.1", 0), partial(handler, directory=str(ROOT)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": 480, "height": 320})

        def shot(t):
            page.goto(f"http://127.0.0.1:{server.server_port}/?t={t}")
            page.wait_for_function("window.fishReport !== undefined", timeout=60_000)
            report = page.evaluate("window.fishReport")
            assert report["ok"], report.get("error")
            return report, page.screenshot()

        yield shot
        browser.close()
    server.shutdown()


def pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def test_three_loads_plays_and_shows_the_fish(browser_page):
    report, png = browser_page(0.4)
    assert report["skinned"] == 1 and report["bones"] == 18
    assert abs(report["duration"] - 3.0) < 1e-4
    assert report["tracks"] >= 16  # root translation and rotation, 15 spine joints
    img = pixels(png)
    fish = np.abs(img - img[0, 0]).sum(axis=2) > 30  # differs from the black background (corner pixel)
    assert (img[0, 0] < 10).all()
    assert 0.01 < fish.mean() < 0.6, fish.mean()  # the fish fills part of the frame, not none and not all
    # and it is coloured like a trout: the mean fish colour is not grey-black
    assert img[fish].mean() > 20


def test_three_poses_change_over_time(browser_page):
    _, a = browser_page(0.4)
    _, b = browser_page(0.55)  # a quarter of a tail beat later at the burst
    diff = np.abs(pixels(a) - pixels(b)).sum(axis=2) > 30
    assert diff.mean() > 0.002
