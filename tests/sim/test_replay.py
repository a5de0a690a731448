"""Replay scene, replay.html and live view (no browser: see test_browser.py)."""

from __future__ import annotations

import base64
import re
import socket
import time
import warnings

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from browser_util import CUBE, TABLES, synthetic_pick_and_place, write_synthetic_run

from sim.viz import replay, scene
from sim.viz.live import LiveView, MeshcatServer, serve_run
from uam_pin import UAM
from uam_pin.errors import InputError, UamError
from uam_pin.paths import URDF_DIR

FPS = 30.0


@pytest.fixture(scope="module")
def uam():
    return UAM.load()


@pytest.fixture(scope="module")
def run(uam):
    return synthetic_pick_and_place(uam, duration=12.0, rate=200.0)


@pytest.fixture(scope="module")
def html_file(uam, run, tmp_path_factory):
    arrays, summary = run
    return replay.write_replay_html(
        uam, arrays, tmp_path_factory.mktemp("replay") / "replay.html", summary=summary, fps=FPS
    )


def _unext(x):
    if isinstance(x, umsgpack.Ext):
        assert x.type == 0x17, x.type
        return np.frombuffer(x.data, dtype=np.float32)
    if isinstance(x, dict):
        return {k: _unext(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_unext(v) for v in x]
    return x


def _decode_html(text: str) -> list[dict]:
    """The commands embedded in a replay.html, in order."""
    body = text.split("var blobs = [", 1)[1].split("];", 1)[0]
    blobs = re.findall(r'"([A-Za-z0-9+/=]+)"', body)
    return [umsgpack.unpackb(base64.b64decode(b), ext_handlers={0x17: lambda e: e}) for b in blobs]


@pytest.fixture(scope="module")
def commands(html_file):
    return _decode_html(html_file.read_text())


def _animation(commands) -> dict:
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is anim
    return {
        a["path"]: {t["name"]: _unext(t) for t in a["clip"]["tracks"]} for a in anim["animations"]
    }


def _strings(x):
    if isinstance(x, str):
        yield x
    elif isinstance(x, dict):
        for v in x.values():
            yield from _strings(v)
    elif isinstance(x, list):
        for v in x:
            yield from _strings(v)


def test_html_is_self_contained(html_file, commands):
    text = html_file.read_text()
    viewer_js = replay.viewer_js()
    assert viewer_js in text  # the viewer bundle is embedded, not linked
    ours = text.replace(viewer_js, "")
    for pattern in ("http://", "https://", "ws://", "wss://", "src=", "<link", "fetch("):
        assert pattern not in ours, pattern
    for s in (s for c in commands for s in _strings(c)):
        assert not re.search(r"(https?|wss?)://", s), s[:80]


def test_scene_contains_robot_paths_tables_and_cube(uam, commands):
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    geom = scene.visual_model(uam)
    for g in geom.geometryObjects:
        joint = uam.model.names[g.parentJoint]
        assert f"/meshcat/uam/visuals/{joint}/{g.name}" in objects
    for link, joint in [
        ("base_link", "root_joint"),
        ("rotor_1", "root_joint"),
        ("rotor_4", "root_joint"),
        ("arm_link1", "arm_joint1"),
        ("arm_link2", "arm_joint2"),
    ]:
        assert f"/meshcat/uam/visuals/{joint}/{link}_0" in objects, link
    # Geometry nodes hold their fixed placement in the joint (URDF visual origins).
    local = {c["path"]: c["matrix"] for c in commands if c["type"] == "set_transform"}
    T = np.array(local["/meshcat/uam/visuals/arm_joint2/arm_link2_0"]).reshape(4, 4).T
    np.testing.assert_allclose(T, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -0.15], [0, 0, 0, 1]])
    for node in (
        "paths/reference",
        "paths/flown",
        "paths/end_effector",
        "scene/table_1",
        "scene/table_2",
        "scene/cube",
        "thrust/shaft",
        "thrust/head",
    ):
        assert f"/meshcat/{node}" in objects, node
    tables = {c["path"]: c["matrix"] for c in commands if c["type"] == "set_transform"}
    for i, table in enumerate(TABLES, start=1):
        T = np.array(tables[f"/meshcat/scene/table_{i}"]).reshape(4, 4).T
        np.testing.assert_allclose(T[:3, 3], table["center_world"])


def test_animation_reproduces_logged_states(uam, run, commands):
    arrays, _ = run
    t, q = arrays["t"], arrays["q"]
    anim = _animation(commands)
    n_frames = int(np.floor((t[-1] - t[0]) * FPS + 1e-9)) + 1
    assert len(anim) == 3 + 3  # root + 2 arm joints, thrust, reference marker, cube
    base = anim["/meshcat/uam/visuals/root_joint"]
    pos = base[".position"]["values"].reshape(-1, 3)
    quat = base[".quaternion"]["values"].reshape(-1, 4)
    times = base[".position"]["times"]
    assert len(pos) == n_frames and len(quat) == n_frames
    np.testing.assert_array_equal(times, np.arange(n_frames))  # frames at FPS
    frame_t = t[0] + np.arange(n_frames) / FPS
    idx = np.array([np.argmin(np.abs(t - tk)) for tk in frame_t])  # nearest logged sample
    assert np.max(np.abs(t[idx] - frame_t)) <= 0.5 / 200.0 + 1e-12
    np.testing.assert_allclose(pos, q[idx, :3], atol=1e-6)
    dots = np.abs(np.sum(quat * q[idx, 3:7], axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-6)
    # The end effector = joint 2 + 0.3 m along its -z (thesis arm URDF), compared
    # with the logged ee_world (frame FK, an independent code path).
    link2 = anim["/meshcat/uam/visuals/arm_joint2"]
    p2 = link2[".position"]["values"].reshape(-1, 3)
    q2 = link2[".quaternion"]["values"].reshape(-1, 4).astype(float)
    ee = np.array(
        [
            p + pin.Quaternion(qq[3], *qq[:3]).normalized().toRotationMatrix() @ [0, 0, -0.3]
            for p, qq in zip(p2, q2, strict=True)
        ]
    )
    np.testing.assert_allclose(ee, arrays["ee_world"][idx], atol=2e-6)
    # Cube: from the payload pose; it sits on table 1 first and on table 2 at the end.
    cube = anim["/meshcat/scene/cube"][".position"]["values"].reshape(-1, 3)
    np.testing.assert_allclose(cube, arrays["payload_world"][idx, :3], atol=1e-6)
    top1 = TABLES[0]["center_world"][2] + TABLES[0]["size"][2] / 2
    top2 = TABLES[1]["center_world"][2] + TABLES[1]["size"][2] / 2
    assert cube[0, 2] == pytest.approx(top1 + CUBE / 2, abs=1e-6)
    assert cube[-1, 2] == pytest.approx(top2 + CUBE / 2, abs=1e-6)
    assert np.linalg.norm(cube[-1, :2] - TABLES[1]["center_world"][:2]) < 0.1
    # The cube rides with the gripper while attached.
    att = arrays["payload_attached"][idx]
    assert att.any()
    np.testing.assert_allclose(
        cube[att], arrays["ee_world"][idx][att] - [0, 0, CUBE / 2], atol=1e-6
    )


def test_thrust_arrow_follows_thrust_and_attitude(uam, run, commands):
    arrays, _ = run
    t = arrays["t"]
    anim = _animation(commands)["/meshcat/thrust"]
    n = len(anim[".scale"]["values"]) // 3
    idx = np.array([np.argmin(np.abs(t - (t[0] + k / FPS))) for k in range(n)])
    scale = anim[".scale"]["values"].reshape(-1, 3)
    expected = scene.THRUST_ARROW_AT_HOVER * arrays["u_real"][idx] / (uam.total_mass * 9.81)
    np.testing.assert_allclose(scale[:, 2], expected, rtol=1e-6)
    np.testing.assert_allclose(scale[:, :2], 1.0)
    quat = anim[".quaternion"]["values"].reshape(-1, 4)
    np.testing.assert_allclose(np.abs(np.sum(quat * arrays["q"][idx, 3:7], axis=1)), 1, atol=1e-6)


def test_80s_run_stays_small(uam, tmp_path):
    arrays, summary = synthetic_pick_and_place(uam, duration=90.0, rate=200.0)
    sizes = {}
    for fps in (30.0, 60.0):
        path = replay.write_replay_html(
            uam, arrays, tmp_path / f"r{fps:g}.html", summary=summary, fps=fps
        )
        sizes[fps] = path.stat().st_size
    print(
        f"replay.html of a 90 s run: {sizes[30.0] / 1e6:.2f} MB at 30 fps, "
        f"{sizes[60.0] / 1e6:.2f} MB at 60 fps"
    )
    assert sizes[30.0] < 2.2e6
    assert sizes[60.0] < 3.2e6
    # Decimation: the animation part grows with the frame rate, not with the 200 Hz log.
    bundle = len(replay.viewer_js())
    assert (sizes[60.0] - bundle) > 1.6 * (sizes[30.0] - bundle)


def test_bad_inputs(uam, run, tmp_path):
    arrays, summary = run
    with pytest.raises(InputError, match="fps"):
        replay.build_scene(uam, arrays, summary, fps=0.0)
    with pytest.raises(InputError, match="nq"):
        replay.build_scene(uam, {**arrays, "q": arrays["q"][:, :5]}, summary)
    with pytest.raises(InputError, match="'q'"):
        replay.build_scene(uam, {"t": arrays["t"]}, summary)
    with pytest.raises(UamError, match="not a run folder.*result.npz"):
        replay.write_replay_for_run(tmp_path)
    with pytest.raises(UamError, match="not a directory"):
        replay.write_replay_for_run(tmp_path / "nope")
    with pytest.raises(UamError, match="not a run folder"):
        serve_run(tmp_path, block=False)  # before any server is started


def test_diverged_run_replays_up_to_last_finite_sample(uam, run):
    arrays, summary = run
    q = arrays["q"].copy()
    q[1000:] = np.nan
    _, info = replay.build_scene(uam, {**arrays, "q": q}, summary)
    assert info["duration"] == pytest.approx(arrays["t"][999], abs=1.0 / FPS)


def test_write_replay_for_run(uam, tmp_path):
    write_synthetic_run(tmp_path / "run", uam, duration=3.0)
    out = replay.write_replay_for_run(tmp_path / "run")
    assert out == tmp_path / "run" / "replay.html"
    cmds = _decode_html(out.read_text())
    assert any(c["path"] == "/meshcat/scene/cube" for c in cmds if c["type"] == "set_object")
    assert not list((tmp_path / "run").glob("*.tmp"))


def test_missing_mesh_listed_once_and_replaced(tmp_path):
    arm = (URDF_DIR / "thesis_arm_2dof.urdf").read_text()
    arm = arm.replace(
        '<geometry><cylinder radius="0.01" length="0.3"/></geometry>',
        '<geometry><mesh filename="meshes/does_not_exist.stl"/></geometry>',
    )
    path = tmp_path / "arm.urdf"
    path.write_text(arm)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        uam = UAM.load(arm=str(path), check_thrust=False)
        arrays = {"t": np.array([0.0, 1.0]), "q": np.tile(uam.neutral_q(), (2, 1))}
        cmds, info = replay.build_scene(uam, arrays)
    about = [w for w in caught if "does_not_exist.stl" in str(w.message)]
    assert len(about) == 1
    assert "arm_link2_missing_mesh" in info["geometries"]
    assert "/meshcat/uam/visuals/arm_joint2/arm_link2_missing_mesh" in {
        c["path"] for c in cmds if c["type"] == "set_object"
    }


def _uv_sphere(n_lat: int, n_lon: int, r: float = 1.0):
    th = np.linspace(0, np.pi, n_lat + 1)[1:-1]
    ph = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    v = [[0, 0, r], [0, 0, -r]]
    v += [
        [r * np.sin(a) * np.cos(b), r * np.sin(a) * np.sin(b), r * np.cos(a)]
        for a in th
        for b in ph
    ]
    v = np.array(v)
    f = []
    ring = lambda i, j: 2 + i * n_lon + (j % n_lon)  # noqa: E731
    for j in range(n_lon):
        f.append([0, ring(0, j), ring(0, j + 1)])
        f.append([1, ring(n_lat - 2, j + 1), ring(n_lat - 2, j)])
        for i in range(n_lat - 2):
            f.append([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)])
            f.append([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)])
    return v, np.array(f)


def _area(v, f):
    return (
        0.5
        * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()
    )


def test_mesh_simplification_keeps_shape():
    v, f = _uv_sphere(100, 200)
    assert len(f) > 30000
    v2, f2 = scene.simplify_mesh(v, f, 4000)
    assert 500 < len(f2) <= 4000
    assert f2.max() < len(v2)
    r = np.linalg.norm(v2, axis=1)
    assert np.all(r < 1.0 + 1e-9) and np.all(r > 0.95)
    assert _area(v2, f2) == pytest.approx(4 * np.pi, rel=0.05)
    # Orientation kept: outward normals (positive signed volume).
    vol = np.einsum("ij,ij->i", v2[f2[:, 0]], np.cross(v2[f2[:, 1]], v2[f2[:, 2]])).sum() / 6
    assert vol == pytest.approx(4 / 3 * np.pi, rel=0.08)


def test_mesh_arm_is_embedded_compactly():
    # Borinot's flying_arm_2 (example-robot-data): two DAE meshes, one above the budget.
    uam = UAM.load(arm="flying_arm_2", check_thrust=False)
    arrays = {"t": np.linspace(0, 2, 401), "q": np.tile(uam.neutral_q(), (401, 1))}
    cmds, info = replay.build_scene(uam, arrays)
    meshes = [c for c in cmds if c["type"] == "set_object" and "/uam/visuals/" in c["path"]]
    assert len(meshes) == len(info["geometries"])
    faces = {}
    for c in meshes:
        for g in c["object"]["geometries"]:
            if "index" in g.get("data", {}):
                faces[c["path"]] = len(g["data"]["index"]["array"].data) // 12
    faces = {path.rsplit("/", 1)[1]: n for path, n in faces.items()}
    assert set(faces) == {"flying_arm_2__link1_0", "flying_arm_2__link2_0"}
    assert all(0 < n <= scene.MAX_TRIANGLES_PER_MESH for n in faces.values())
    assert faces["flying_arm_2__link2_0"] == 3384  # under budget: as is
    html = replay.scene_html(cmds, info=info)
    assert len(html) < len(replay.viewer_js()) + 0.6e6


# ----------------------------------------------------------------------------- live


@pytest.fixture(scope="module")
def server():
    with MeshcatServer() as srv:
        yield srv


def _scene_commands(server) -> list[dict]:
    html = server.get_scene_html()
    blobs = re.findall(r"base64,([A-Za-z0-9+/=]+)\"", html)
    return [umsgpack.unpackb(base64.b64decode(b), ext_handlers={0x17: lambda e: e}) for b in blobs]


def test_live_view_streams_the_state(uam, run, server):
    arrays, summary = run
    view = LiveView(uam, realtime=False, fps=1000.0, scene=summary["scene"], server=server)
    try:
        k = 1500
        q = arrays["q"][k]
        view.update(
            float(arrays["t"][k]), q, {"u": 20.0, "payload_world": arrays["payload_world"][k]}
        )
        assert view.flush(5.0)
    finally:
        view.close()
    assert server.alive  # not owned by the view
    transforms = {
        c["path"]: c["matrix"] for c in _scene_commands(server) if c["type"] == "set_transform"
    }
    T = np.array(transforms["/meshcat/uam/visuals/root_joint"]).reshape(4, 4).T
    np.testing.assert_allclose(T[:3, 3], q[:3], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], pin.Quaternion(q[3:7]).toRotationMatrix(), atol=1e-9)
    C = np.array(transforms["/meshcat/scene/cube"]).reshape(4, 4).T
    np.testing.assert_allclose(C[:3, 3], arrays["payload_world"][k, :3], atol=1e-9)
    A = np.array(transforms["/meshcat/thrust"]).reshape(4, 4).T
    length = np.linalg.norm(A[:3, 2])
    assert length == pytest.approx(scene.THRUST_ARROW_AT_HOVER * 20.0 / (uam.total_mass * 9.81))


def test_live_view_skips_the_updates_between_its_frames(uam, run, server):
    """A fast run calls update() far more often than 30 times a second: all but ~30 a
    second are skipped (a clock check), so the view does not slow the run. The cost per
    call is printed, not asserted (a speed goal is not a test)."""
    arrays, _ = run
    q = arrays["q"]
    view = LiveView(uam, realtime=False, fps=30.0, server=server)
    try:
        n = 20000
        start = time.perf_counter()
        for i in range(n):
            view.update(i * 1e-4, q[i % len(q)])
        elapsed = time.perf_counter() - start
        view.flush(5.0)
    finally:
        view.close()
    print(f"LiveView.update: {1e6 * elapsed / n:.2f} us per call, {view.frames_sent} frames sent")
    assert 1 <= view.frames_sent <= 30.0 * elapsed + 3 and view.frames_sent < n / 100


def test_live_view_realtime_pacing(uam, run, server):
    arrays, _ = run
    view = LiveView(uam, realtime=True, fps=30.0, server=server)
    try:
        start = time.monotonic()
        for i in range(31):
            view.update(0.01 * i, arrays["q"][i])
        elapsed = time.monotonic() - start
    finally:
        view.close()
    assert elapsed >= 0.29  # simulated 0.30 s are not shown faster than real time
    assert elapsed < 2.0


def test_busy_port_falls_back_to_the_next_free_one():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        if port > 65535 - 100:
            pytest.skip("ephemeral port too high to test the fallback range")
        with MeshcatServer(port=port) as srv:
            assert srv.port != port and port < srv.port < port + 20
            assert srv.url == f"http://127.0.0.1:{srv.port}/static/"
            with socket.create_connection(("127.0.0.1", srv.port), timeout=5):
                pass


def test_no_free_port_is_a_clear_error():
    # Hold PORT_TRIES consecutive ports, then ask for the first of them.
    from sim.viz.live import PORT_TRIES

    for base in range(47000, 60000, 997):
        held = []
        try:
            for p in range(base, base + PORT_TRIES):
                s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                held.append(s)
                s.bind(("127.0.0.1", p))
                s.listen()
        except OSError:
            for s in held:
                s.close()
            continue
        try:
            with pytest.raises(UamError, match=f"no free web port on 127.0.0.1 in {base}"):
                MeshcatServer(port=base)
        finally:
            for s in held:
                s.close()
        return
    pytest.skip("no block of free ports to hold")


def test_cli_replay_html_and_bad_folder(uam, tmp_path, capsys):
    from sim.cli.uam import main

    write_synthetic_run(tmp_path / "run", uam, duration=2.0)
    out = tmp_path / "again.html"
    assert main(["replay", str(tmp_path / "run"), "--html", str(out)]) == 0
    assert any(c["type"] == "set_animation" for c in _decode_html(out.read_text()))
    (tmp_path / "empty").mkdir()
    assert main(["replay", str(tmp_path / "empty")]) == 2
    assert "not a run folder" in capsys.readouterr().err


def test_bare_vehicle_and_no_optional_arrays():
    uam = UAM.load(arm=None)
    n = 61
    q = np.tile(uam.neutral_q(), (n, 1))
    q[:, 2] = np.linspace(0.0, 1.0, n)  # climbs 1 m in 2 s
    cmds, info = replay.build_scene(uam, {"t": np.linspace(0, 2, n), "q": q})
    anim = _animation(cmds)
    assert set(anim) == {"/meshcat/uam/visuals/root_joint", "/meshcat/thrust"}
    z = anim["/meshcat/uam/visuals/root_joint"][".position"]["values"].reshape(-1, 3)[:, 2]
    np.testing.assert_allclose(z, np.linspace(0.0, 1.0, n)[::1], atol=1e-6)  # 30 fps == log rate
    paths = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert "/meshcat/paths/end_effector" not in paths and "/meshcat/scene/cube" not in paths


def test_live_view_turns_off_when_the_server_stops(uam, run):
    arrays, _ = run
    srv = MeshcatServer()
    view = LiveView(uam, realtime=False, fps=1000.0, server=srv)
    try:
        srv.close()  # the server goes away while the simulation runs
        start = time.monotonic()
        for i in range(200):
            view.update(i * 1e-3, arrays["q"][i])
            time.sleep(0.002)
        assert time.monotonic() - start < 5.0
        assert view.flush(1.0) is False  # nothing was delivered
        view.update(1.0, arrays["q"][0])  # still callable, a no-op
    finally:
        view.close()
