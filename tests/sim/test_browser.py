"""replay.html and the live replay page in a real (headless) Chromium.

Debian's ``/usr/bin/chromium`` driven by Selenium through ``/usr/bin/chromedriver``
(no browser download). Skipped when they are missing, except under ``CI=true``.
"""

from __future__ import annotations

import base64
import io
import os
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest
from browser_util import (
    SCENE_TREE_JS,
    SEEK_JS,
    chromium_or_skip,
    console_errors,
    headless_chromium,
    network_requests,
    save_screenshot,
    wait_until_ready,
    write_synthetic_run,
)

from sim.viz import replay
from uam_pin import UAM

REPO = Path(__file__).resolve().parents[2]

# World position of a scene node after the animation was applied, and its pixel.
NODE_JS = """
var node = viewer.scene_tree;
for (var name of arguments[0]) { node = node.children[name]; if (!node) return null; }
var obj = node.object;
obj.updateMatrixWorld(true);
var cam = viewer.camera;
cam.updateMatrixWorld(true);
var p = obj.position.clone();
obj.getWorldPosition(p);                       // three.js world (y up)
var ndc = p.clone().project(cam);
var canvas = viewer.renderer.domElement;
return {
  three: [p.x, p.y, p.z],
  px: [(ndc.x + 1) / 2 * canvas.width, (1 - ndc.y) / 2 * canvas.height],
};
"""

BASE = ["meshcat", "uam", "visuals", "root_joint"]


@pytest.fixture(scope="module")
def driver():
    chromium_or_skip()
    with headless_chromium(800, 600) as drv:
        drv.get("about:blank")
        drv.get_log("performance")  # drop the browser's own start-up traffic
        drv.get_log("browser")
        yield drv


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    uam = UAM.load()
    path = tmp_path_factory.mktemp("run") / "pick_and_place"
    arrays, _ = write_synthetic_run(path, uam, duration=12.0)
    replay.write_replay_for_run(path)
    return path, arrays


@pytest.fixture(scope="module")
def replay_page(driver, run_dir):
    """replay.html opened from file://; returns the requests and console errors of the load."""
    path, _ = run_dir
    driver.get((path / "replay.html").as_uri())
    wait_until_ready(driver)
    driver.execute_script("return 1")
    return network_requests(driver), console_errors(driver)


def _png_array(data_url: str) -> np.ndarray:
    from PIL import Image

    png = base64.b64decode(data_url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _three_to_world(p):
    # meshcat's scene root turns z-up (world NWU) into three.js's y-up: (x, y, z) -> (x, z, -y).
    return np.array([p[0], -p[2], p[1]])


def test_replay_opens_offline_without_errors(replay_page, run_dir):
    requests, errors = replay_page
    assert errors == []
    schemes = {urlparse(u).scheme for u in requests}
    assert schemes <= {"file", "data"}, sorted(u[:80] for u in requests)
    assert any(u.startswith("file://") and u.endswith("replay.html") for u in requests)


def test_scene_tree_has_robot_paths_tables_and_cube(driver, replay_page):
    nodes = set(driver.execute_script(SCENE_TREE_JS))
    for name in (
        "/meshcat/uam/visuals/root_joint/base_link_0",
        "/meshcat/uam/visuals/root_joint/rotor_1_0",
        "/meshcat/uam/visuals/root_joint/rotor_4_0",
        "/meshcat/uam/visuals/arm_joint1/arm_link1_0",
        "/meshcat/uam/visuals/arm_joint2/arm_link2_0",
        "/meshcat/paths/reference",
        "/meshcat/paths/flown",
        "/meshcat/paths/end_effector",
        "/meshcat/scene/table_1",
        "/meshcat/scene/table_2",
        "/meshcat/scene/cube",
        "/meshcat/thrust",
    ):
        assert name in nodes, name
    n_actions = driver.execute_script("return viewer.animator.actions.length")
    assert n_actions == 3 + 3  # 3 joints, thrust arrow, reference marker, cube


def test_animation_in_browser_matches_logged_states(driver, replay_page, run_dir):
    _, arrays = run_dir
    t, q = arrays["t"], arrays["q"]
    for t_s in (0.0, 3.3, 7.9):
        driver.execute_script(SEEK_JS, t_s)
        k = int(np.argmin(np.abs(t - t_s)))
        base = driver.execute_script(NODE_JS, BASE)
        np.testing.assert_allclose(_three_to_world(base["three"]), q[k, :3], atol=2e-3)
        cube = driver.execute_script(NODE_JS, ["meshcat", "scene", "cube"])
        np.testing.assert_allclose(
            _three_to_world(cube["three"]), arrays["payload_world"][k, :3], atol=2e-3
        )


def test_screenshots_differ_where_the_vehicle_is(driver, replay_page, tmp_path):
    shots, pixels = [], []
    for t_s in (1.0, 7.0):
        shots.append(_png_array(driver.execute_script(SEEK_JS, t_s)))
        pixels.append(driver.execute_script(NODE_JS, BASE)["px"])
    a, b = shots
    h, w, _ = a.shape
    # Upright: the arm's elbow (joint 2) hangs below the vehicle on screen too.
    elbow = driver.execute_script(NODE_JS, ["meshcat", "uam", "visuals", "arm_joint2"])["px"]
    assert elbow[1] > pixels[1][1] + 5
    assert np.linalg.norm(np.subtract(pixels[0], pixels[1])) > 30  # the vehicle moved on screen
    for x, y in pixels:
        assert 0 <= x < w and 0 <= y < h  # and stayed in view
        r = 12
        patch = (slice(max(0, int(y) - r), int(y) + r), slice(max(0, int(x) - r), int(x) + r))
        assert np.abs(a[patch] - b[patch]).mean() > 10.0
    # Far from everything that moves (the bottom-left corner: ground), nothing changes.
    np.testing.assert_array_equal(a[-40:, :40], b[-40:, :40])


def test_save_screenshot_writes_the_canvas(driver, replay_page, run_dir, tmp_path):
    from PIL import Image

    path, _ = run_dir
    out = save_screenshot(path / "replay.html", 2.0, tmp_path / "s.png", 320, 240, driver)
    img = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    assert img.shape[:2] == (240, 320)
    assert img.std() > 5.0  # a rendered scene, not a blank canvas
    if os.environ.get("UAM_WRITE_DOC_IMG") == "1":  # the README's picture
        doc = save_screenshot(
            path / "replay.html", 6.0, REPO / "docs" / "img" / "replay.png", 640, 400, driver
        )
        assert doc.stat().st_size < 300_000


def test_live_replay_page_loads_on_loopback(driver, run_dir):
    from sim.viz.live import serve_run

    path, _ = run_dir
    driver.get("about:blank")
    driver.get_log("performance")
    driver.get_log("browser")
    server = serve_run(path, block=False)
    try:
        assert urlparse(server.url).hostname == "127.0.0.1"
        driver.get(server.url)
        nodes = []
        for _ in range(200):
            nodes = driver.execute_script(SCENE_TREE_JS)
            if "/meshcat/scene/cube" in nodes and driver.execute_script(
                "return viewer.animator.actions.length"
            ):
                break
            driver.implicitly_wait(0)
            import time

            time.sleep(0.05)
        assert "/meshcat/uam/visuals/root_joint/base_link_0" in nodes
        assert "/meshcat/scene/cube" in nodes and "/meshcat/paths/flown" in nodes
        requests = network_requests(driver)
        errors = console_errors(driver)
    finally:
        server.close()
    assert errors == []
    origins = {(urlparse(u).scheme, urlparse(u).netloc) for u in requests}
    origins.discard(("data", ""))
    allowed = {("http", f"127.0.0.1:{server.port}"), ("ws", f"127.0.0.1:{server.port}")}
    assert origins <= allowed, origins
    assert ("ws", f"127.0.0.1:{server.port}") in origins
