"""The self-contained ``replay.html`` of a UAM run: the scene and its animation.

The static scene comes from ``sim.viz.scene`` (the UAM, the thrust arrow, the
tables, the camera). On top of it a replay draws

- ``paths/reference``, ``paths/flown`` and ``paths/end_effector`` as lines;
- ``markers/reference``: a sphere at the current reference position;
- for pick and place ``scene/cube`` (pose from ``payload_world``), for IBVS the
  target lines and the camera footprint;

and animates the joints, the thrust arrow, the marker and the cube. The animation
is resampled at ``fps`` (default 30) from the logged samples (nearest sample, no
interpolation of the logged states) and stored as float32 keyframe tracks, so an
80 s run stays around 2 MB. The same commands go into a static HTML file
(:func:`write_replay_html`) or to a live meshcat server (``sim.viz.live``), so no
server is needed to make a replay file.
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import umsgpack

from sim.io.run_folder import load_run, write_atomic
from sim.viz.scene import (
    COLORS,
    THRUST_ARROW_AT_HOVER,
    draw_line,
    frame_id,
    node_path,
    recording_viewer,
    stage,
    static_scene,
    thrust_arrow_length,
)
from uam_pin.errors import InputError, UamError
from uam_pin.frames import T_FLIP

__all__ = [
    "DEFAULT_FPS",
    "build_scene",
    "viewer_js",
    "scene_html",
    "write_replay_html",
    "write_replay_for_run",
    "load_run_folder",
]

#: Default replay frame rate [1/s].
DEFAULT_FPS = 30.0


def _f32(x: np.ndarray) -> umsgpack.Ext:
    """A float32 typed array for the viewer's msgpack decoder (ext 0x17)."""
    return umsgpack.Ext(0x17, np.ascontiguousarray(x, dtype=np.float32).tobytes())


def _nearest_indices(t: np.ndarray, t_frames: np.ndarray) -> np.ndarray:
    """Index of the logged sample nearest to each frame time."""
    idx = np.clip(np.searchsorted(t, t_frames), 1, len(t) - 1)
    left_closer = (t_frames - t[idx - 1]) <= (t[idx] - t_frames)
    return np.where(left_closer, idx - 1, idx)


def _frame_times(t: np.ndarray, fps: float) -> np.ndarray:
    n_frames = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    return t[0] + np.arange(n_frames) / fps


def _check_arrays(uam, arrays: dict) -> tuple[np.ndarray, np.ndarray]:
    for key in ("t", "q"):
        if key not in arrays:
            raise InputError(f"replay: the result arrays have no {key!r} (keys: {sorted(arrays)})")
    t = np.asarray(arrays["t"], dtype=float).reshape(-1)
    q = np.asarray(arrays["q"], dtype=float)
    if q.ndim != 2 or q.shape != (len(t), uam.nq):
        raise InputError(f"replay: q has shape {q.shape}, expected ({len(t)}, {uam.nq}) = (N, nq)")
    if len(t) < 1:
        raise InputError("replay: the run has no samples")
    if len(t) > 1 and not np.all(np.diff(t) > 0):
        raise InputError("replay: t must be strictly increasing")
    finite = np.all(np.isfinite(q), axis=1)
    if not finite.all():  # a diverged run: replay up to the last finite sample
        last = int(np.argmin(finite))
        if last == 0:
            raise InputError("replay: q is not finite at the first sample")
        t, q = t[:last], q[:last]
    return t, q


def _quat_continuous(quat_xyzw: np.ndarray) -> np.ndarray:
    """Flip signs so consecutive quaternions have a non-negative dot product."""
    out = np.array(quat_xyzw, dtype=float)
    for k in range(1, len(out)):
        if np.dot(out[k], out[k - 1]) < 0.0:
            out[k] = -out[k]
    return out


def _track(name: str, jstype: str, values: np.ndarray) -> dict:
    """A three.js keyframe track with one key per frame (times in frames)."""
    values = np.asarray(values, dtype=float)
    return {
        "name": "." + name,
        "type": jstype,
        "times": _f32(np.arange(len(values), dtype=float)),
        "values": _f32(values.reshape(-1)),
    }


def _clip(path: str, fps: float, tracks: list[dict]) -> dict:
    return {"path": path, "clip": {"fps": float(fps), "name": "default", "tracks": tracks}}


def build_scene(
    uam,
    arrays: dict,
    summary: dict | None = None,
    fps: float = DEFAULT_FPS,
    play: bool = True,
) -> tuple[list[dict], dict]:
    """All meshcat commands of a run's scene and its animation.

    Args:
        uam: the run's ``uam_pin.UAM``.
        arrays: result arrays (``result.npz``): ``t`` (N,) [s], ``q`` (N, nq) NWU
            free-flyer configuration; optional ``p_ref_ned`` (N, 3) [m],
            ``ee_world`` (N, 3) [m], ``u_real``/``u_cmd`` (N,) [N],
            ``payload_world`` (N, 7) [xyz m, quat xyzw], ``footprint_ned`` (N, 4, 3) [m].
        summary: optional ``summary.json`` dict; ``summary['scene']`` gives
            ``tables`` (``center_world``, ``size`` [m]), ``cube_size`` [m] and
            ``ground_lines_world`` (IBVS).
        fps: animation frame rate [1/s], 1 to 120.
        play: start playing when loaded.

    Returns:
        (commands, info): the lowered commands (last one ``set_animation``) and a
        dict with ``fps``, ``n_frames``, ``t0``, ``duration`` [s], ``nodes`` (scene
        node paths) and ``geometries`` (visual geometry names).
    """
    import meshcat.geometry as mg

    if not (np.isfinite(fps) and 1.0 <= fps <= 120.0):
        raise InputError(f"replay: fps must be in [1, 120], got {fps}")
    t, q = _check_arrays(uam, arrays)
    scene = (summary or {}).get("scene") or {}
    window, vis = recording_viewer()
    viz = static_scene(vis, uam, q[0], scene)
    joint_nodes = viz.joint_nodes()
    p_ref_world, path_nodes = _paths(vis, uam, arrays, q)
    nodes = [node for _, node in joint_nodes] + path_nodes + ["thrust"]
    if p_ref_world is not None:
        vis["markers/reference"].set_object(
            mg.Sphere(0.03), mg.MeshLambertMaterial(color=COLORS["marker"], opacity=0.6)
        )
        nodes.append("markers/reference")
    tables = scene.get("tables") or []
    nodes += [f"scene/table_{i}" for i in range(1, len(tables) + 1)]
    nodes += _ibvs_overlays(vis, scene, arrays)
    payload = arrays.get("payload_world")
    if payload is not None:
        cube = float(scene.get("cube_size", 0.1))
        vis["scene/cube"].set_object(
            mg.Box([cube, cube, cube]), mg.MeshLambertMaterial(color=COLORS["cube"])
        )
        nodes.append("scene/cube")

    # Camera, ground and background. meshcat's orbit target is the origin; replay.html
    # moves it to the centre (window.uamReplay.camera_target_world), a live page keeps
    # the origin.
    pts = [q[:, :3]] + ([p_ref_world] if p_ref_world is not None else [])
    pts += [np.asarray(tb["center_world"], dtype=float)[None] for tb in tables]
    target = stage(vis, np.vstack(pts))

    t_frames = _frame_times(t, fps)
    idx = _nearest_indices(t, t_frames) if len(t) > 1 else np.zeros(len(t_frames), dtype=int)
    clips = _joint_clips(uam, q, idx, joint_nodes, fps)
    clips.append(_thrust_clip(uam, arrays, q, idx, fps))
    if p_ref_world is not None:
        ref = _track("position", "vector3", np.nan_to_num(p_ref_world[idx]))
        clips.append(_clip(node_path("markers/reference"), fps, [ref]))
    if payload is not None:
        clips.append(_cube_clip(np.asarray(payload, dtype=float)[: len(t)], idx, fps))
    commands = list(window.commands)
    commands.append(
        {
            "type": "set_animation",
            "path": "",
            "animations": clips,
            "options": {"play": bool(play), "repetitions": 1},
        }
    )
    geometries = viz.visual_model.geometryObjects
    info = {
        "fps": float(fps),
        "n_frames": len(t_frames),
        "t0": float(t[0]),
        "duration": float(t_frames[-1] - t_frames[0]),
        "nodes": nodes,
        "geometries": [g.name for g in geometries],
        "geometry_nodes": [viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in geometries],
        "frame_sample_index": idx,
        "camera_target_world": [float(x) for x in target],
    }
    return commands, info


def _paths(vis, uam, arrays: dict, q: np.ndarray) -> tuple[np.ndarray | None, list[str]]:
    """The flown, reference and end-effector paths (world NWU); (reference or None, nodes)."""
    n = len(q)
    draw_line(vis, "paths/flown", q[:, :3], COLORS["flown"])
    nodes = ["paths/flown"]
    p_ref_world = None
    if "p_ref_ned" in arrays:
        p_ref_world = (np.asarray(arrays["p_ref_ned"], dtype=float)[:n]) @ T_FLIP.T
        draw_line(vis, "paths/reference", p_ref_world, COLORS["reference"])
        nodes.append("paths/reference")
    ee_world = None
    if "ee_world" in arrays:
        ee_world = np.asarray(arrays["ee_world"], dtype=float)[:n]
    elif uam.ee_frame is not None and uam.model.existFrame(uam.ee_frame):
        fid = frame_id(uam.model, uam.ee_frame)
        data = uam.model.createData()
        ee_world = np.empty((n, 3))
        for k in range(n):
            pin.framesForwardKinematics(uam.model, data, q[k])
            ee_world[k] = data.oMf[fid].translation
    if ee_world is not None:
        draw_line(vis, "paths/end_effector", ee_world, COLORS["end_effector"])
        nodes.append("paths/end_effector")
    return p_ref_world, nodes


def _ibvs_overlays(vis, scene: dict, arrays: dict) -> list[str]:
    """IBVS (Ch. 3): the target lines on the ground and the camera footprint (its outline
    at the first and last sample, and the path of its centre); their nodes."""
    nodes = []
    for i, line in enumerate(scene.get("ground_lines_world") or [], start=1):
        draw_line(vis, f"scene/line_{i}", np.asarray(line, dtype=float), COLORS["ground_line"])
        nodes.append(f"scene/line_{i}")
    footprint = arrays.get("footprint_ned")
    if footprint is not None and len(footprint):
        corners = np.asarray(footprint, dtype=float) * np.array([1.0, -1.0, -1.0])
        for name, k in (("first", 0), ("last", len(corners) - 1)):
            outline = np.vstack([corners[k], corners[k][:1]])
            draw_line(vis, f"scene/footprint_{name}", outline, COLORS["footprint"])
            nodes.append(f"scene/footprint_{name}")
        draw_line(vis, "paths/footprint_centre", corners.mean(axis=1), COLORS["footprint"])
        nodes.append("paths/footprint_centre")
    return nodes


def _joint_clips(uam, q, idx, joint_nodes, fps: float) -> list[dict]:
    """One position + quaternion clip per moving joint node, at the frame samples ``idx``."""
    pos = np.empty((len(joint_nodes), len(idx), 3))
    quat = np.empty((len(joint_nodes), len(idx), 4))
    data = uam.model.createData()
    for k, i in enumerate(idx):
        pin.forwardKinematics(uam.model, data, q[i])
        for g, (j, _) in enumerate(joint_nodes):
            M = data.oMi[j]
            pos[g, k] = M.translation
            quat[g, k] = pin.Quaternion(M.rotation).coeffs()  # x, y, z, w
    return [
        _clip(
            node_path(node),
            fps,
            [
                _track("position", "vector3", pos[g]),
                _track("quaternion", "quaternion", _quat_continuous(quat[g])),
            ],
        )
        for g, (_, node) in enumerate(joint_nodes)
    ]


def _thrust_clip(uam, arrays: dict, q, idx, fps: float) -> dict:
    """The thrust arrow rides the base; its length follows ``u_real`` (or ``u_cmd``)."""
    scale = np.ones((len(idx), 3))
    u = arrays.get("u_real", arrays.get("u_cmd"))
    if u is not None:
        u = np.nan_to_num(np.asarray(u, dtype=float).reshape(-1)[: len(q)][idx])
        scale[:, 2] = thrust_arrow_length(u, uam.total_mass)
    else:
        scale[:, 2] = THRUST_ARROW_AT_HOVER
    return _clip(
        node_path("thrust"),
        fps,
        [
            _track("position", "vector3", q[idx, :3]),
            _track("quaternion", "quaternion", _quat_continuous(q[idx, 3:7])),
            _track("scale", "vector3", scale),
        ],
    )


def _cube_clip(payload: np.ndarray, idx, fps: float) -> dict:
    """The cube's pose track from ``payload_world`` (N, 7)."""
    pp = np.nan_to_num(payload[idx])
    pq = pp[:, 3:7].copy()
    bad = np.linalg.norm(pq, axis=1) < 1e-9
    pq[bad] = [0.0, 0.0, 0.0, 1.0]
    pq /= np.linalg.norm(pq, axis=1)[:, None]
    return _clip(
        node_path("scene/cube"),
        fps,
        [
            _track("position", "vector3", pp[:, :3]),
            _track("quaternion", "quaternion", _quat_continuous(pq)),
        ],
    )


def viewer_js() -> str:
    """meshcat's viewer bundle (``main.min.js``), embedded in every replay.html."""
    import meshcat

    path = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def scene_html(
    commands: list[dict], title: str = "uam-pin replay", info: dict | None = None
) -> str:
    """One self-contained HTML page: meshcat's viewer, the scene and its animation.

    The commands are msgpack-packed and base64-embedded, decoded synchronously in
    order (no ``fetch``), so the page requests nothing from the network.
    ``window.uamReplay`` holds ``info`` (minus arrays) and ``ready`` once loaded.
    """
    blobs = [base64.b64encode(umsgpack.packb(c)).decode("ascii") for c in commands]
    meta = {k: v for k, v in (info or {}).items() if not isinstance(v, np.ndarray)}
    meta["title"] = title
    safe_title = (
        title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
    )
    js_blobs = ",\n".join(f'"{b}"' for b in blobs)
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{safe_title}</title>
<style>
body {{ margin: 0; overflow: hidden; font-family: sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#uam-info {{ position: absolute; left: 8px; top: 6px; color: #fff; font-size: 13px;
  text-shadow: 0 0 3px #000; pointer-events: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="uam-info">{safe_title}<br><span id="uam-time"></span></div>
<script>
{viewer_js()}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
window.uamReplay = {json.dumps(meta)};
window.uamReplay.ready = false;
(function () {{
  var blobs = [
{js_blobs}
  ];
  for (var i = 0; i < blobs.length; i++) {{
    var s = atob(blobs[i]);
    var bytes = new Uint8Array(s.length);
    for (var j = 0; j < s.length; j++) bytes[j] = s.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
  blobs = null;
  var c = window.uamReplay.camera_target_world;
  if (c) {{  // three.js coordinates of the camera are world (x, z, -y)
    viewer.controls.target.set(c[0], c[2], -c[1]);
    viewer.controls.update();
    viewer.set_dirty();
  }}
  viewer.gui.open();
  if (viewer.gui.__folders && viewer.gui.__folders.Scene) viewer.gui.__folders.Scene.close();
  var span = document.getElementById("uam-time");
  var t0 = window.uamReplay.t0 || 0;
  function tick() {{
    span.textContent = "t = " + (t0 + viewer.animator.time).toFixed(2) + " s";
    requestAnimationFrame(tick);
  }}
  tick();
  window.uamReplay.ready = true;
}})();
</script>
</body>
</html>
"""


def write_replay_html(
    uam,
    arrays: dict,
    path: str | Path,
    summary: dict | None = None,
    fps: float = DEFAULT_FPS,
    title: str | None = None,
) -> Path:
    """Write a self-contained ``replay.html`` of a run (no network needed to view it).

    Args:
        uam: the run's ``uam_pin.UAM``.
        arrays: result arrays (see ``build_scene``).
        path: output file; written to a temporary name, then renamed.
        summary: optional ``summary.json`` dict (tables and cube of pick and place).
        fps: animation frame rate [1/s] (30 to 60 is sensible).
        title: page title; default from the summary's manifest, if any.

    Returns:
        The path written.
    """
    path = Path(path)
    commands, info = build_scene(uam, arrays, summary=summary, fps=fps)
    if title is None:
        title = _title(summary, path)
    return write_atomic(path, scene_html(commands, title=title, info=info))


def _title(summary: dict | None, path: Path) -> str:
    summary = summary or {}
    sources = [summary, summary.get("manifest") or {}, summary.get("config") or {}]
    parts = ["uam-pin replay"]
    for key in ("scenario", "controller", "arm"):
        value = next((src[key] for src in sources if isinstance(src.get(key), str)), None)
        if value:
            parts.append(f"{key} {value}")
    if len(parts) == 1:
        parts.append(path.parent.name)
    return " | ".join(parts)


def load_run_folder(run_dir: str | Path):
    """Load a run folder for a replay: ``(uam, arrays, summary, config)``.

    ``sim.io.run_folder.load_run`` after a check that names what is missing.

    Raises:
        UamError: ``run_dir`` is not a folder or has no ``result.npz``.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UamError(f"{run_dir}: not a run folder (it is not a directory)")
    if not (run_dir / "result.npz").is_file():
        present = ", ".join(sorted(p.name for p in run_dir.iterdir())[:8]) or "nothing"
        raise UamError(
            f"{run_dir}: not a run folder: no result.npz (found: {present}); "
            "pass a folder written by `uam run`"
        )
    return load_run(run_dir)


def write_replay_for_run(
    run_dir: str | Path, path: str | Path | None = None, fps: float = DEFAULT_FPS
) -> Path:
    """Write ``run_dir/replay.html`` (or ``path``) from a run folder on disk.

    Returns:
        The path written.
    """
    run_dir = Path(run_dir)
    uam, arrays, summary, config = load_run_folder(run_dir)
    summary = dict(summary)
    summary.setdefault("config", config)
    out = Path(path) if path is not None else run_dir / "replay.html"
    return write_replay_html(uam, arrays, out, summary=summary, fps=fps)
