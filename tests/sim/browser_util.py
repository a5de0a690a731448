"""Helpers for the replay tests: a synthetic pick-and-place run, a headless Chromium, checks.

The synthetic run is kinematically exact: the end effector follows a planned
path (above table 1, down to the cube, up, across, down onto table 2, up), the
arm swings, and the vehicle position is solved from the end-effector position
through Pinocchio's forward kinematics, so ``ee_world`` equals FK(q) and the
cube rides exactly with the gripper.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sim.viz.scene import frame_id
from uam_pin.errors import UamError
from uam_pin.frames import T_FLIP

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"

TABLES = [
    {"center_world": [1.0, 0.0, 0.35], "size": [0.5, 0.5, 0.7]},
    {"center_world": [-1.0, 1.0, 0.35], "size": [0.5, 0.5, 0.7]},
]
CUBE = 0.1


def chromium_or_skip() -> None:
    """Skip when Chromium/Selenium are missing; fail instead when ``CI=true``."""
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if shutil.which(p) is None]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("python package selenium")
    if missing:
        msg = "browser tests need " + ", ".join(missing) + " (.ci/install-browser.sh)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(msg + " -- required under CI=true")
        pytest.skip(msg)


def _smooth(s: np.ndarray) -> np.ndarray:
    """C2 step from 0 to 1 on s in [0, 1] (quintic)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def synthetic_pick_and_place(uam, duration: float = 12.0, rate: float = 200.0):
    """Arrays and summary of a kinematically exact pick-and-place (``result.npz`` key names).

    Args:
        uam: a ``uam_pin.UAM`` with an end-effector frame.
        duration: run length [s].
        rate: sample rate [Hz].

    Returns:
        (arrays, summary): ``t, q, p_ref_ned, psi_ref, u_real, u_cmd, ee_world,
        payload_world, payload_attached`` and ``{"status", "scene": {...}}``.
    """
    n = int(round(duration * rate)) + 1
    t = np.arange(n) / rate
    s = t / duration
    top1 = np.array(TABLES[0]["center_world"]) + [0, 0, TABLES[0]["size"][2] / 2]
    top2 = np.array(TABLES[1]["center_world"]) + [0, 0, TABLES[1]["size"][2] / 2]
    grasp1 = top1 + [0, 0, CUBE]  # gripper at the cube's top face
    grasp2 = top2 + [0, 0, CUBE]
    up = np.array([0, 0, 0.35])
    # Phases (fractions of the duration): descend, grasp, ascend, transfer, descend, release, up.
    k = [0.0, 0.15, 0.25, 0.35, 0.65, 0.75, 0.85, 1.0]
    d1 = _smooth((s - k[0]) / (k[1] - k[0]))
    a1 = _smooth((s - k[2]) / (k[3] - k[2]))
    tr = _smooth((s - k[3]) / (k[4] - k[3]))
    d2 = _smooth((s - k[4]) / (k[5] - k[4]))
    a2 = _smooth((s - k[6]) / (k[7] - k[6]))
    horiz = (1 - tr)[:, None] * grasp1 + tr[:, None] * grasp2
    height = up[2] * ((1 - d1) + a1 * (1 - tr) + tr * (1 - d2) + a2)
    height = np.minimum(height, up[2])
    ee_des = horiz + height[:, None] * np.array([0, 0, 1.0])
    t_grasp, t_release = k[1] * duration * 1.25, k[5] * duration * 1.1
    attached = (t >= t_grasp) & (t < t_release)

    alpha = np.zeros((n, uam.n_arm))
    if uam.n_arm:
        alpha[:, 0] = 0.35 * np.sin(2 * np.pi * t / duration)
    if uam.n_arm > 1:
        alpha[:, 1] = 0.25 * np.sin(4 * np.pi * t / duration)
    psi = 0.6 * np.sin(2 * np.pi * t / duration)
    # Tilt from the planned horizontal acceleration (small-angle), NWU.
    acc = np.gradient(np.gradient(ee_des, t, axis=0), t, axis=0)
    roll = -acc[:, 1] / 9.81
    pitch = acc[:, 0] / 9.81

    model, data = uam.model, uam.model.createData()
    fid = frame_id(model, uam.ee_frame)
    q = np.zeros((n, model.nq))
    ee = np.zeros((n, 3))
    for i in range(n):
        R = pin.rpy.rpyToMatrix(roll[i], pitch[i], psi[i])
        qi = np.concatenate([np.zeros(3), pin.Quaternion(R).coeffs(), alpha[i]])
        pin.framesForwardKinematics(model, data, qi)
        qi[:3] = ee_des[i] - data.oMf[fid].translation
        q[i] = qi
        pin.framesForwardKinematics(model, data, qi)
        ee[i] = data.oMf[fid].translation
    payload = np.zeros((n, 7))
    payload[:, 6] = 1.0
    cube_on_1 = top1 + [0, 0, CUBE / 2]
    payload[:, :3] = cube_on_1
    carried = ee - [0, 0, CUBE / 2]
    payload[attached, :3] = carried[attached]
    i_rel = int(np.argmax(t >= t_release))
    after = t >= t_release
    payload[after, :3] = [carried[i_rel, 0], carried[i_rel, 1], top2[2] + CUBE / 2]
    g_ned = np.zeros(3)
    u = uam.total_mass * 9.81 * (1 + 0.3 * np.sin(2 * np.pi * t / duration) ** 2)
    arrays = {
        "t": t,
        "q": q,
        "p_ref_ned": (q[:, :3] + [0.02, 0.0, 0.0]) @ T_FLIP.T + g_ned,
        "psi_ref": -psi,
        "u_cmd": u,
        "u_real": u,
        "ee_world": ee,
        "alpha": alpha,
        "payload_world": payload,
        "payload_attached": attached,
    }
    summary = {
        "status": "completed",
        "metrics": {},
        "manifest": {"scenario": "pick_and_place (synthetic)", "controller": "none"},
        "scene": {"tables": TABLES, "cube_size": CUBE},
    }
    return arrays, summary


def write_synthetic_run(run_dir: Path, uam, duration: float = 12.0, rate: float = 200.0):
    """A run folder (``result.npz``, ``summary.json``, ``config.toml``) of the synthetic run."""
    arrays, summary = synthetic_pick_and_place(uam, duration, rate)
    run_dir.mkdir(parents=True, exist_ok=True)
    np.savez(run_dir / "result.npz", **arrays)
    (run_dir / "summary.json").write_text(json.dumps(summary))
    arm = getattr(uam, "arm_name", None) or "thesis"
    (run_dir / "config.toml").write_text(
        f'scenario = "pick_and_place"\nvehicle = "thesis"\narm = "{arm}"\nduration = {duration}\n'
    )
    return arrays, summary


def network_requests(driver) -> list[str]:
    """URLs the page requested (Chromium performance log, Network.requestWillBeSent)."""
    urls = []
    for entry in driver.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg.get("method") == "Network.requestWillBeSent":
            urls.append(msg["params"]["request"]["url"])
        elif msg.get("method") == "Network.webSocketCreated":
            urls.append(msg["params"]["url"])
    return urls


def console_errors(driver) -> list[str]:
    """SEVERE console messages of the page."""
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


SCENE_TREE_JS = """
var out = [];
function walk(node, prefix) {
  for (var name in node.children) {
    var p = prefix + "/" + name;
    out.push(p);
    walk(node.children[name], p);
  }
}
walk(viewer.scene_tree, "");
return out;
"""


# --------------------------------------------------------------------------- chromium


#: Flags for a headless Chromium that talks to nothing but the page it is given.
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    "--mute-audio",
)

class headless_chromium:  # noqa: N801  (used as a context manager, like open())
    """A Selenium-driven headless Chromium (Debian's ``chromium`` + ``chromium-driver``).

    No browser is downloaded: the binaries are ``/usr/bin/chromium`` and
    ``/usr/bin/chromedriver``. Console and network events are logged
    (``goog:loggingPrefs``) so callers can read them with ``get_log``.

    Usage: ``with headless_chromium(width, height) as driver: ...``.
    """

    def __init__(self, width: int = 960, height: int = 640) -> None:
        self.width, self.height = int(width), int(height)
        self.driver = None
        self._profile = None

    def __enter__(self):
        try:
            from selenium import webdriver
            from selenium.webdriver.chrome.service import Service
        except ImportError as exc:
            raise UamError("screenshots need selenium: `pip install selenium`") from exc
        for exe in (CHROMIUM, CHROMEDRIVER):
            if not Path(exe).is_file():
                raise UamError(
                    f"{exe} not found: install Debian's chromium and chromium-driver "
                    "(`apt-get install -y chromium chromium-driver`)"
                )
        self._profile = tempfile.TemporaryDirectory(prefix="uam-chromium-")
        options = webdriver.ChromeOptions()
        options.binary_location = CHROMIUM
        for flag in CHROMIUM_FLAGS:
            options.add_argument(flag)
        options.add_argument(f"--user-data-dir={self._profile.name}")
        options.add_argument(f"--window-size={self.width},{self.height}")
        options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
        self.driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
        self.driver.set_page_load_timeout(60)
        self.driver.set_script_timeout(60)
        return self.driver

    def __exit__(self, *exc) -> None:
        if self.driver is not None:
            self.driver.quit()
        if self._profile is not None:
            self._profile.cleanup()


#: JavaScript: pause the animation and show the frame at scene time ``arguments[0]`` [s].
SEEK_JS = """
var t = arguments[0] - (window.uamReplay && window.uamReplay.t0 || 0);
var a = viewer.animator;
if (!a.playing) { a.play(); }
a.pause();
a.seek(t);
a.display_progress(t);
viewer.render();
return viewer.renderer.domElement.toDataURL("image/png");
"""


def wait_until_ready(driver, timeout_s: float = 60.0) -> None:
    """Wait until a replay page (``window.uamReplay.ready``) has loaded its scene."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if driver.execute_script("return !!(window.uamReplay && window.uamReplay.ready)"):
            return
        time.sleep(0.05)
    raise UamError(f"the replay page did not load within {timeout_s} s")


def save_screenshot(
    html_path: str | Path,
    t: float,
    png_path: str | Path,
    width: int = 960,
    height: int = 640,
    driver=None,
) -> Path:
    """Render ``replay.html`` at scene time ``t`` [s] in headless Chromium, save a PNG.

    The PNG is the 3D canvas only (no GUI panel), ``width`` x ``height`` pixels.
    ``driver``: a Selenium driver to reuse (it is left on the replay page); None
    starts a ``headless_chromium`` for this one picture.

    Raises:
        UamError: no Chromium/Selenium, or the page does not load.
    """
    html_path = Path(html_path).resolve()
    if not html_path.is_file():
        raise UamError(f"{html_path}: no such replay file")
    if driver is None:
        with headless_chromium(max(width, 500), max(height, 400)) as own:
            return save_screenshot(html_path, t, png_path, width, height, driver=own)
    driver.get(html_path.as_uri())
    wait_until_ready(driver)
    png = render_png(driver, t, width, height)
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    png_path.write_bytes(png)
    return png_path


def render_png(driver, t: float, width: int | None = None, height: int | None = None) -> bytes:
    """PNG bytes of a loaded replay page's canvas at scene time ``t`` [s].

    ``width`` x ``height`` resizes the canvas first (independent of the window).
    """
    if width is not None and height is not None:
        driver.execute_script(
            "viewer.set_3d_pane_size(arguments[0], arguments[1]);", int(width), int(height)
        )
    data_url = driver.execute_script(SEEK_JS, float(t))
    return base64.b64decode(data_url.split(",", 1)[1])
