"""The meshcat scene of a UAM run and its self-contained ``replay.html``.

The scene is built once as a list of *lowered* meshcat commands (the msgpack-ready
dicts that ``meshcat.commands`` produce), recorded through a window object that
stands in for meshcat's ZMQ server. The same list is written into a static HTML
file (``write_replay_html``) or sent to a live meshcat server (``sim.live``), so
no server is needed to make a replay file.

Scene content (world = Pinocchio NWU, z up, which is also meshcat's frame, so the
thesis's NED flight is shown upright):

- the composed UAM from its URDF, loaded by Pinocchio's ``MeshcatVisualizer``
  (meshes are re-encoded compactly and simplified to a triangle budget; links
  whose mesh files are missing get a small primitive);
- ``paths/reference``, ``paths/flown`` and ``paths/end_effector`` as lines;
- ``thrust``: an arrow along the body ``+z`` (FLU) whose length follows ``u``;
- ``markers/reference``: a sphere at the current reference position;
- for pick and place: ``scene/table_<i>`` and ``scene/cube`` (pose from
  ``payload_world``).

The animation is resampled at ``fps`` (default 30) from the logged samples
(nearest sample, no interpolation of the logged states) and stored as float32
keyframe tracks, so an 80 s run stays around 2 MB.
"""

from __future__ import annotations

import base64
import json
import math
import re
import time
import warnings
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from pinocchio.visualize import MeshcatVisualizer

from uam_pin.errors import InputError, UamError
from uam_pin.frames import T_FLIP

__all__ = [
    "RecordingWindow",
    "UamMeshcatVisualizer",
    "visual_model",
    "build_scene",
    "scene_html",
    "write_replay_html",
    "write_replay_for_run",
    "load_run_folder",
    "frame_id",
    "stage",
    "headless_chromium",
    "save_screenshot",
    "render_png",
    "wait_until_ready",
    "SEEK_JS",
    "CHROMIUM_FLAGS",
    "ROOT_NODE",
    "DEFAULT_FPS",
    "MAX_TRIANGLES_PER_MESH",
]

#: meshcat node under which the UAM's visuals live: ``/meshcat/uam/visuals/<geom>``.
ROOT_NODE = "uam"

#: Default replay frame rate [1/s].
DEFAULT_FPS = 30.0

#: Meshes with more triangles are simplified (vertex clustering) for the replay.
MAX_TRIANGLES_PER_MESH = 4000

#: Lines (paths) are decimated to at most this many points.
MAX_LINE_POINTS = 4000

#: Length of the thrust arrow at hover thrust (u = m g) [m].
THRUST_ARROW_AT_HOVER = 0.35

_GRAVITY = 9.81

_COLORS = {
    "reference": 0x2E7D32,
    "flown": 0x1565C0,
    "end_effector": 0xC62828,
    "thrust": 0xFF6F00,
    "table": 0x8D6E63,
    "cube": 0x43A047,
    "marker": 0x2E7D32,
    "missing": 0xFF00FF,
    "ground_line": 0x212121,
    "footprint": 0x7B1FA2,
}


# --------------------------------------------------------------------------- recording


class RecordingWindow:
    """Stands in for ``meshcat.visualizer.ViewerWindow``: records lowered commands.

    ``meshcat.Visualizer(window=RecordingWindow())`` starts no server; every
    ``set_object``/``set_transform``/``set_property`` call appends the command's
    ``lower()`` dict to ``commands``.
    """

    def __init__(self) -> None:
        self.commands: list[dict] = []
        self.web_url = None

    def send(self, command) -> None:
        """Record one meshcat command (anything with ``lower()``)."""
        self.commands.append(command.lower())

    def close(self) -> None:  # meshcat.Visualizer.close() calls this
        pass


def _path(name: str) -> str:
    """meshcat path string of a node below the default ``/meshcat`` root."""
    return meshcat.path.Path(("meshcat",)).append(name).lower()


def _f32(x: np.ndarray) -> umsgpack.Ext:
    """A float32 typed array for the viewer's msgpack decoder (ext 0x17)."""
    return umsgpack.Ext(0x17, np.ascontiguousarray(x, dtype=np.float32).tobytes())


# --------------------------------------------------------------------------- geometry


def _cluster_simplify(
    vertices: np.ndarray, faces: np.ndarray, max_faces: int
) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering simplification to at most ``max_faces`` triangles.

    Vertices are snapped to a grid whose cell grows until the surviving
    (non-degenerate, distinct) triangles fit the budget; each cluster becomes
    the mean of its vertices. Orientation of the kept triangles is preserved.
    """
    if len(faces) <= max_faces:
        return vertices, faces
    lo = vertices.min(axis=0)
    diag = float(np.linalg.norm(vertices.max(axis=0) - lo)) or 1.0
    cell = diag / 150.0
    for _ in range(30):
        keys = np.floor((vertices - lo) / cell).astype(np.int64)
        _, inv = np.unique(keys, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        f = inv[faces]
        ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
        f = f[ok]
        _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
        f = f[np.sort(first)]
        if len(f) <= max_faces or len(f) < 8:
            break
        cell *= 1.25
    n = int(inv.max()) + 1
    v = np.zeros((n, 3))
    np.add.at(v, inv, vertices)
    v /= np.bincount(inv, minlength=n)[:, None]
    used, remap = np.unique(f, return_inverse=True)
    return v[used], remap.reshape(f.shape)


class UamMeshcatVisualizer(MeshcatVisualizer):
    """Pinocchio's meshcat visualizer, with one moving node per joint and compact meshes.

    - Node layout: ``<root>/visuals/<joint name>/<geometry name>``. A geometry node
      holds its fixed placement in its parent joint (times ``meshScale``); only the
      joint nodes move (``display`` sends ``oMi``), so a replay animates one node
      per joint instead of one per geometry.
    - Mesh files (STL, DAE, OBJ) are not embedded raw: the triangles Pinocchio
      loaded (through coal) are simplified to ``max_triangles`` and sent as a
      float32/uint32 ``TriangularMeshGeometry``; the URDF material colour is kept.
    """

    max_triangles = MAX_TRIANGLES_PER_MESH

    def getViewerNodeName(self, geometry_object, geometry_type):  # noqa: N802
        if geometry_type is pin.GeometryType.VISUAL:
            group = self.viewerVisualGroupName
        else:
            group = self.viewerCollisionGroupName
        return f"{group}/{self.model.names[geometry_object.parentJoint]}/{geometry_object.name}"

    def joint_nodes(self) -> list[tuple[int, str]]:
        """(joint id, node name) of every joint that carries visual geometry."""
        joints = sorted({g.parentJoint for g in self.visual_model.geometryObjects})
        return [(j, f"{self.viewerVisualGroupName}/{self.model.names[j]}") for j in joints]

    def updatePlacements(self, geometry_type):  # noqa: N802
        """Send each geometry's fixed placement in its joint (its node's parent)."""
        if geometry_type == pin.GeometryType.VISUAL:
            geom_model = self.visual_model
        else:
            geom_model = self.collision_model
        for obj in geom_model.geometryObjects:
            T = obj.placement.homogeneous @ np.diag([*obj.meshScale, 1.0])
            self.viewer[self.getViewerNodeName(obj, geometry_type)].set_transform(T)

    def display(self, q=None):
        """Place the joint nodes at configuration q (nq,)."""
        if q is not None:
            pin.forwardKinematics(self.model, self.data, q)
        for j, node in self.joint_nodes():
            self.viewer[node].set_transform(self.data.oMi[j].homogeneous)

    def loadViewerGeometryObject(self, geometry_object, geometry_type, color=None):  # noqa: N802
        geom = geometry_object.geometry
        if hasattr(geom, "num_tris") and hasattr(geom, "tri_indices") and geom.num_tris > 0:
            node = self.viewer[self.getViewerNodeName(geometry_object, geometry_type)]
            vertices = np.asarray(geom.vertices(), dtype=float)
            scale = np.asarray(geometry_object.meshScale, dtype=float)
            if np.all(scale != 0.0):  # coal's vertices are scaled; the placement scales again
                vertices = vertices / scale
            faces = np.empty((geom.num_tris, 3), dtype=np.int64)
            for k in range(geom.num_tris):
                tri = geom.tri_indices(k)
                faces[k] = (tri[0], tri[1], tri[2])
            vertices, faces = _cluster_simplify(vertices, faces, self.max_triangles)
            rgba = geometry_object.meshColor if color is None else color
            material = mg.MeshLambertMaterial(color=_rgb_int(rgba))
            if float(rgba[3]) < 1.0:
                material.transparent = True
                material.opacity = float(rgba[3])
            node.set_object(mg.TriangularMeshGeometry(vertices, faces.astype(np.uint32)), material)
            return
        super().loadViewerGeometryObject(geometry_object, geometry_type, color)


def _rgb_int(rgba) -> int:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


_MISSING_RE = re.compile(r"\(link (?P<link>[^)]+)\)\s*$")


def visual_model(uam) -> pin.GeometryModel:
    """The visual GeometryModel of a UAM, primitives in place of missing meshes.

    The composer (``uam_pin.compose``) has already listed missing mesh files in one
    warning and dropped those visuals; each link named in ``uam.missing_meshes``
    gets a small magenta sphere here, so every link stays visible.

    Args:
        uam: a ``uam_pin.UAM`` (uses ``model``, ``urdf``, ``package_dirs``,
            ``missing_meshes``).

    Returns:
        pin.GeometryModel of the VISUAL geometries.
    """
    package_dirs = [str(d) for d in getattr(uam, "package_dirs", ())]
    geom_model = pin.buildGeomFromUrdfString(
        uam.model, uam.urdf, pin.GeometryType.VISUAL, package_dirs=package_dirs
    )
    for entry in getattr(uam, "missing_meshes", ()):
        match = _MISSING_RE.search(str(entry))
        if match is None or not uam.model.existFrame(match["link"]):
            continue
        frame_id = uam.model.getFrameId(match["link"])
        frame = uam.model.frames[frame_id]
        import coal

        obj = pin.GeometryObject(
            f"{match['link']}_missing_mesh",
            frame.parentJoint,
            frame_id,
            frame.placement,
            coal.Sphere(0.025),
        )
        obj.meshColor = np.array([1.0, 0.0, 1.0, 1.0])
        geom_model.addGeometryObject(obj)
    return geom_model


# --------------------------------------------------------------------------- arrays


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


def _decimate_line(points: np.ndarray) -> np.ndarray:
    points = points[np.all(np.isfinite(points), axis=1)]
    step = max(1, int(math.ceil(len(points) / MAX_LINE_POINTS)))
    out = points[::step]
    if len(points) and not np.array_equal(out[-1], points[-1]):
        out = np.vstack([out, points[-1]])
    return out


def _line(vis, name: str, points_world: np.ndarray, color: int) -> None:
    pts = _decimate_line(np.asarray(points_world, dtype=float))
    if len(pts) < 2:
        return
    vis[name].set_object(
        mg.Line(mg.PointsGeometry(pts.T.astype(np.float32)), mg.LineBasicMaterial(color=color))
    )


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


# --------------------------------------------------------------------------- scene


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
        arrays: result arrays (keys of SIM_API.md): ``t`` (N,) [s], ``q`` (N, nq)
            NWU free-flyer configuration; optional ``p_ref_ned`` (N, 3) [m],
            ``ee_world`` (N, 3) [m], ``u_real``/``u_cmd`` (N,) [N],
            ``payload_world`` (N, 7) [xyz m, quat xyzw].
        summary: optional ``summary.json`` dict; ``summary['scene']`` gives
            ``tables`` (``center_world``, ``size`` [m]) and ``cube_size`` [m].
        fps: animation frame rate [1/s], 1 to 120.
        play: start playing when loaded.

    Returns:
        (commands, info): the lowered commands (last one ``set_animation``) and a
        dict with ``fps``, ``n_frames``, ``t0``, ``duration`` [s], ``nodes`` (scene
        node paths) and ``geometries`` (visual geometry names).
    """
    if not (np.isfinite(fps) and 1.0 <= fps <= 120.0):
        raise InputError(f"replay: fps must be in [1, 120], got {fps}")
    t, q = _check_arrays(uam, arrays)
    n = len(t)
    scene = (summary or {}).get("scene") or {}
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)

    # The robot, through Pinocchio's visualizer.
    geom_model = visual_model(uam)
    viz = UamMeshcatVisualizer(uam.model, None, geom_model)
    viz.initViewer(viewer=vis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        viz.loadViewerModel(rootNodeName=ROOT_NODE)
    viz.display(q[0])
    joint_nodes = viz.joint_nodes()
    nodes = [node for _, node in joint_nodes]

    # Paths (world NWU).
    p_world = q[:, :3]
    _line(vis, "paths/flown", p_world, _COLORS["flown"])
    nodes.append("paths/flown")
    p_ref_world = None
    if "p_ref_ned" in arrays:
        p_ref_world = (np.asarray(arrays["p_ref_ned"], dtype=float)[:n]) @ T_FLIP.T
        _line(vis, "paths/reference", p_ref_world, _COLORS["reference"])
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
        _line(vis, "paths/end_effector", ee_world, _COLORS["end_effector"])
        nodes.append("paths/end_effector")

    # Thrust arrow: unit shaft + head along +z of the node, scaled along z.
    shaft = 0.8
    vis["thrust/shaft"].set_object(
        mg.Cylinder(shaft, 0.008), mg.MeshLambertMaterial(color=_COLORS["thrust"])
    )
    vis["thrust/shaft"].set_transform(_y_to_z(np.array([0.0, 0.0, shaft / 2])))
    vis["thrust/head"].set_object(
        mg.Cylinder(1.0 - shaft, radiusTop=0.0, radiusBottom=0.025),
        mg.MeshLambertMaterial(color=_COLORS["thrust"]),
    )
    vis["thrust/head"].set_transform(_y_to_z(np.array([0.0, 0.0, shaft + (1.0 - shaft) / 2])))
    nodes.append("thrust")

    if p_ref_world is not None:
        vis["markers/reference"].set_object(
            mg.Sphere(0.03), mg.MeshLambertMaterial(color=_COLORS["marker"], opacity=0.6)
        )
        nodes.append("markers/reference")

    tables = scene.get("tables") or []
    for i, table in enumerate(tables, start=1):
        size = np.asarray(table["size"], dtype=float)
        center = np.asarray(table["center_world"], dtype=float)
        vis[f"scene/table_{i}"].set_object(
            mg.Box(size.tolist()), mg.MeshLambertMaterial(color=_COLORS["table"])
        )
        vis[f"scene/table_{i}"].set_transform(_translation(center))
        nodes.append(f"scene/table_{i}")
    # IBVS (Ch. 3): the target lines on the ground and the camera footprint (its outline
    # at the first and last sample, and the path of its centre).
    for i, line in enumerate(scene.get("ground_lines_world") or [], start=1):
        _line(vis, f"scene/line_{i}", np.asarray(line, dtype=float), _COLORS["ground_line"])
        nodes.append(f"scene/line_{i}")
    footprint = arrays.get("footprint_ned")
    if footprint is not None and len(footprint):
        corners = np.asarray(footprint, dtype=float) * np.array([1.0, -1.0, -1.0])
        for name, k in (("first", 0), ("last", len(corners) - 1)):
            outline = np.vstack([corners[k], corners[k][:1]])
            _line(vis, f"scene/footprint_{name}", outline, _COLORS["footprint"])
            nodes.append(f"scene/footprint_{name}")
        _line(vis, "paths/footprint_centre", corners.mean(axis=1), _COLORS["footprint"])
        nodes.append("paths/footprint_centre")
    payload = arrays.get("payload_world")
    if payload is not None:
        payload = np.asarray(payload, dtype=float)[:n]
        cube = float(scene.get("cube_size", 0.1))
        vis["scene/cube"].set_object(
            mg.Box([cube, cube, cube]), mg.MeshLambertMaterial(color=_COLORS["cube"])
        )
        nodes.append("scene/cube")

    # Camera, ground and background. meshcat's orbit target is the origin; replay.html
    # moves it to the centre (window.uamReplay.camera_target_world), a live page keeps
    # the origin.
    pts = [p_world] + ([p_ref_world] if p_ref_world is not None else [])
    pts += [np.asarray(tb["center_world"], dtype=float)[None] for tb in tables]
    target = stage(vis, np.vstack(pts))

    # Animation tracks at the replay frame rate.
    t_frames = _frame_times(t, fps)
    idx = _nearest_indices(t, t_frames) if n > 1 else np.zeros(len(t_frames), dtype=int)
    n_frames = len(t_frames)
    n_nodes = len(joint_nodes)
    pos = np.empty((n_nodes, n_frames, 3))
    quat = np.empty((n_nodes, n_frames, 4))
    data = uam.model.createData()
    for k, i in enumerate(idx):
        pin.forwardKinematics(uam.model, data, q[i])
        for g, (j, _) in enumerate(joint_nodes):
            M = data.oMi[j]
            pos[g, k] = M.translation
            quat[g, k] = pin.Quaternion(M.rotation).coeffs()  # x, y, z, w
    clips = []
    for g, (_, node) in enumerate(joint_nodes):
        clips.append(
            _clip(
                _path(node),
                fps,
                [
                    _track("position", "vector3", pos[g]),
                    _track("quaternion", "quaternion", _quat_continuous(quat[g])),
                ],
            )
        )
    base_pos = q[idx, :3]
    base_quat = _quat_continuous(q[idx, 3:7])
    thrust_scale = np.ones((n_frames, 3))
    u = arrays.get("u_real", arrays.get("u_cmd"))
    if u is not None:
        u = np.nan_to_num(np.asarray(u, dtype=float).reshape(-1)[:n][idx])
        thrust_scale[:, 2] = THRUST_ARROW_AT_HOVER * u / (uam.total_mass * _GRAVITY)
    else:
        thrust_scale[:, 2] = THRUST_ARROW_AT_HOVER
    thrust_scale[:, 2] = np.maximum(thrust_scale[:, 2], 1e-3)
    clips.append(
        _clip(
            _path("thrust"),
            fps,
            [
                _track("position", "vector3", base_pos),
                _track("quaternion", "quaternion", base_quat),
                _track("scale", "vector3", thrust_scale),
            ],
        )
    )
    if p_ref_world is not None:
        ref = np.nan_to_num(p_ref_world[idx])
        clips.append(_clip(_path("markers/reference"), fps, [_track("position", "vector3", ref)]))
    if payload is not None:
        pp = np.nan_to_num(payload[idx])
        pq = pp[:, 3:7].copy()
        bad = np.linalg.norm(pq, axis=1) < 1e-9
        pq[bad] = [0.0, 0.0, 0.0, 1.0]
        pq /= np.linalg.norm(pq, axis=1)[:, None]
        clips.append(
            _clip(
                _path("scene/cube"),
                fps,
                [
                    _track("position", "vector3", pp[:, :3]),
                    _track("quaternion", "quaternion", _quat_continuous(pq)),
                ],
            )
        )
    commands = list(window.commands)
    commands.append(
        {
            "type": "set_animation",
            "path": "",
            "animations": clips,
            "options": {"play": bool(play), "repetitions": 1},
        }
    )
    info = {
        "fps": float(fps),
        "n_frames": n_frames,
        "t0": float(t[0]),
        "duration": float(t_frames[-1] - t_frames[0]),
        "nodes": nodes,
        "geometries": [g.name for g in geom_model.geometryObjects],
        "geometry_nodes": [
            viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in geom_model.geometryObjects
        ],
        "frame_sample_index": idx,
        "camera_target_world": [float(x) for x in target],
    }
    return commands, info


def stage(vis, points_world: np.ndarray, look_at_origin: bool = False) -> np.ndarray:
    """Camera, ground grid and background for a scene spanning ``points_world`` (M, 3).

    The camera looks from the south-east and above, far enough to see every point.

    Returns:
        (3,) the point the camera looks at (world) [m].
    """
    pts = np.asarray(points_world, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        pts = np.zeros((1, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = np.zeros(3) if look_at_origin else 0.5 * (lo + hi)
    radius = float(max(np.max(np.linalg.norm(pts, axis=1)), 0.5))
    extent = np.max(np.linalg.norm(pts - target, axis=1)) if look_at_origin else None
    half = float(max(0.5 * np.linalg.norm(hi - lo) if extent is None else extent, 0.4))
    d = 1.35 * half + 0.9
    offset_world = np.array([0.55, -0.8, 0.45]) * d / np.linalg.norm([0.55, -0.8, 0.45])
    cam_world = target + offset_world
    # meshcat's camera node is rotated: its (x, y, z) is world (x, z, -y).
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [cam_world[0], cam_world[2], -cam_world[1]]
    )
    _ground_grid(vis, radius)
    vis["/Background"].set_property("top_color", [0.93, 0.95, 0.98])
    vis["/Background"].set_property("bottom_color", [0.62, 0.67, 0.74])
    return target


def _ground_grid(vis, radius: float, spacing: float = 0.5) -> None:
    """A ground grid (z = 0) of short segments, in place of meshcat's 20 m lines.

    Long lines that cross the camera's near plane vanish in some software
    renderers (headless Chromium's SwiftShader); short segments do not.
    """
    half = spacing * math.ceil((radius + 1.0) / spacing)
    ticks = np.arange(-half, half + 1e-9, spacing)
    a, b = ticks[:-1], ticks[1:]
    segs = []
    for c in ticks:
        segs.append(np.stack([a, np.full_like(a, c), b, np.full_like(a, c)], axis=1))
        segs.append(np.stack([np.full_like(a, c), a, np.full_like(a, c), b], axis=1))
    s = np.concatenate(segs)
    pts = np.zeros((2 * len(s), 3))
    pts[0::2, :2] = s[:, :2]
    pts[1::2, :2] = s[:, 2:]
    vis["ground"].set_object(
        mg.LineSegments(
            mg.PointsGeometry(pts.T.astype(np.float32)), mg.LineBasicMaterial(color=0x8A8F99)
        )
    )
    vis["/Grid"].set_property("visible", False)


def frame_id(model: pin.Model, name: str) -> int:
    """Id of the frame ``name`` (the first one when a link and its joint share it)."""
    for i, frame in enumerate(model.frames):
        if frame.name == name:
            return i
    raise InputError(f"no frame named {name!r} in the model")


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _y_to_z(p: np.ndarray) -> np.ndarray:
    """Transform that turns three.js's y-axis cylinders to the node's z-axis, at p."""
    T = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
    T[:3, 3] = p
    return T


# --------------------------------------------------------------------------- html


def _viewer_js() -> str:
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
{_viewer_js()}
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
    html = scene_html(commands, title=title, info=info)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(path)
    return path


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


# --------------------------------------------------------------------------- run folders


def load_run_folder(run_dir: str | Path):
    """Load a run folder: ``(uam, arrays, summary, config)``.

    Uses ``sim.results.load_run`` when the simulator provides it; otherwise reads
    ``result.npz``, ``summary.json`` and ``config.toml`` and rebuilds the UAM
    from the config's ``vehicle``, ``arm`` and ``mount``.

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
    try:
        from sim.results import load_run  # the simulator's loader, when present
    except ImportError:
        load_run = None
    if load_run is not None:
        return load_run(run_dir)
    import tomllib

    from uam_pin import UAM

    with np.load(run_dir / "result.npz", allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    summary = {}
    if (run_dir / "summary.json").is_file():
        summary = json.loads((run_dir / "summary.json").read_text())
    config = {}
    if (run_dir / "config.toml").is_file():
        config = tomllib.loads((run_dir / "config.toml").read_text())
    arm = config.get("arm", "thesis")
    uam = UAM.load(
        vehicle=config.get("vehicle", "thesis"),
        arm=None if arm in (None, "none", "") else arm,
        mount=config.get("mount") or None,
        check_thrust=False,
    )
    return uam, arrays, summary, config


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

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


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
        import tempfile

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
