"""The meshcat scene of a UAM run: what ``replay.html`` and the live view both draw.

The scene is recorded as *lowered* meshcat commands (the msgpack-ready dicts that
``meshcat.commands`` produce) through a :class:`RecordingWindow` that stands in for
meshcat's ZMQ server; ``sim.viz.replay`` writes them into a static HTML file and
``sim.viz.live`` sends them to a live server.

World = Pinocchio NWU, z up, which is also meshcat's frame, so the thesis's NED
flight is shown upright. :func:`static_scene` draws the parts both views share:

- the composed UAM from its URDF, loaded by Pinocchio's ``MeshcatVisualizer``
  (:func:`visualizer_class`: one moving node per joint, meshes simplified to a
  triangle budget; links whose mesh files are missing get a small primitive);
- ``thrust``: an arrow along the body ``+z`` (FLU), unit length, scaled along z by
  :func:`thrust_arrow_length`;
- for pick and place: ``scene/table_<i>`` from the run's ``scene`` entry;

and :func:`stage` sets the camera, a ground grid and the background. meshcat is
imported on first use only (it and Pinocchio's visualizers cost about 0.5 s).
"""

from __future__ import annotations

import functools
import math
import re
import sys
import types
import warnings

import coal
import numpy as np
import pinocchio as pin

from uam_pin.errors import InputError
from uam_pin.model import GRAVITY

__all__ = [
    "ROOT_NODE",
    "MAX_TRIANGLES_PER_MESH",
    "MAX_LINE_POINTS",
    "THRUST_ARROW_AT_HOVER",
    "COLORS",
    "RecordingWindow",
    "recording_viewer",
    "visualizer_class",
    "node_path",
    "simplify_mesh",
    "visual_model",
    "static_scene",
    "thrust_arrow_length",
    "draw_line",
    "stage",
    "frame_id",
    "translation",
    "y_to_z",
]

#: meshcat node under which the UAM's visuals live: ``/meshcat/uam/visuals/<geom>``.
ROOT_NODE = "uam"

#: Meshes with more triangles are simplified (vertex clustering) for the replay.
MAX_TRIANGLES_PER_MESH = 4000

#: Lines (paths) are decimated to at most this many points.
MAX_LINE_POINTS = 4000

#: Length of the thrust arrow at hover thrust (u = m g) [m].
THRUST_ARROW_AT_HOVER = 0.35

#: Colours of the scene's parts (0xRRGGBB).
COLORS = {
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


def recording_viewer():
    """(window, vis): a ``meshcat.Visualizer`` that records into a :class:`RecordingWindow`."""
    import meshcat

    window = RecordingWindow()
    return window, meshcat.Visualizer(window=window)


def node_path(name: str) -> str:
    """meshcat path string of a node below the default ``/meshcat`` root."""
    import meshcat.path

    return meshcat.path.Path(("meshcat",)).append(name).lower()


def simplify_mesh(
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


@functools.cache
def visualizer_class() -> type:
    """``UamMeshcatVisualizer``: Pinocchio's meshcat visualizer, one moving node per joint.

    - Node layout: ``<root>/visuals/<joint name>/<geometry name>``. A geometry node
      holds its fixed placement in its parent joint (times ``meshScale``); only the
      joint nodes move (``display`` sends ``oMi``), so a replay animates one node
      per joint instead of one per geometry; ``joint_nodes()`` lists them.
    - Mesh files (STL, DAE, OBJ) are not embedded raw: the triangles Pinocchio
      loaded (through coal) are simplified to ``MAX_TRIANGLES_PER_MESH`` and sent as
      a float32/uint32 ``TriangularMeshGeometry``; the URDF material colour is kept.

    The class is made on first use (:func:`_meshcat_visualizer`), which a run without a
    replay or a live view never pays.
    """
    MeshcatVisualizer = _meshcat_visualizer()  # noqa: N806 - a class

    class UamMeshcatVisualizer(MeshcatVisualizer):
        getViewerNodeName = _node_name  # noqa: N815 - pinocchio's hook names
        updatePlacements = _update_placements  # noqa: N815
        display = _display
        joint_nodes = _joint_nodes

        def loadViewerGeometryObject(self, geometry_object, geometry_type, color=None):  # noqa: N802
            if not _load_mesh(self, geometry_object, geometry_type, color):
                super().loadViewerGeometryObject(geometry_object, geometry_type, color)

    return UamMeshcatVisualizer


def _meshcat_visualizer() -> type:
    """``pinocchio.visualize.MeshcatVisualizer``, without importing the viser viewer.

    The package's ``__init__`` imports every viewer; viser's imports trimesh and with
    it scipy.spatial (about 1 s, half of what writing a 90 s replay took), for a viewer
    this project never uses. While the package is first imported, that one module is
    a stub; it is removed afterwards, so an explicit ``import
    pinocchio.visualize.viser_visualizer`` later still gets the real one (only the
    package attribute ``ViserVisualizer`` is missing).
    """
    name = "pinocchio.visualize.viser_visualizer"
    if "pinocchio.visualize" in sys.modules or name in sys.modules:
        from pinocchio.visualize import MeshcatVisualizer

        return MeshcatVisualizer
    stub = types.ModuleType(name)
    stub.ViserVisualizer = None
    sys.modules[name] = stub
    try:
        from pinocchio.visualize import MeshcatVisualizer
    finally:
        del sys.modules[name]
        package = sys.modules.get("pinocchio.visualize")
        for attr in ("viser_visualizer", "ViserVisualizer"):
            if package is not None and attr in vars(package):
                delattr(package, attr)
    return MeshcatVisualizer


def _node_name(viz, geometry_object, geometry_type) -> str:
    """``<root>/visuals/<joint>/<geometry>``: a geometry's node below its joint's."""
    if geometry_type is pin.GeometryType.VISUAL:
        group = viz.viewerVisualGroupName
    else:
        group = viz.viewerCollisionGroupName
    return f"{group}/{viz.model.names[geometry_object.parentJoint]}/{geometry_object.name}"


def _joint_nodes(viz) -> list[tuple[int, str]]:
    """(joint id, node name) of every joint that carries visual geometry."""
    joints = sorted({g.parentJoint for g in viz.visual_model.geometryObjects})
    return [(j, f"{viz.viewerVisualGroupName}/{viz.model.names[j]}") for j in joints]


def _update_placements(viz, geometry_type) -> None:
    """Send each geometry's fixed placement in its joint (its node's parent)."""
    if geometry_type == pin.GeometryType.VISUAL:
        geom_model = viz.visual_model
    else:
        geom_model = viz.collision_model
    for obj in geom_model.geometryObjects:
        T = obj.placement.homogeneous @ np.diag([*obj.meshScale, 1.0])
        viz.viewer[viz.getViewerNodeName(obj, geometry_type)].set_transform(T)


def _display(viz, q=None) -> None:
    """Place the joint nodes at configuration q (nq,)."""
    if q is not None:
        pin.forwardKinematics(viz.model, viz.data, q)
    for j, node in viz.joint_nodes():
        viz.viewer[node].set_transform(viz.data.oMi[j].homogeneous)


def _load_mesh(viz, geometry_object, geometry_type, color=None) -> bool:
    """Send a triangle mesh, simplified (:func:`simplify_mesh`); False if it is none."""
    import meshcat.geometry as mg

    geom = geometry_object.geometry
    if not (hasattr(geom, "num_tris") and hasattr(geom, "tri_indices") and geom.num_tris > 0):
        return False
    node = viz.viewer[viz.getViewerNodeName(geometry_object, geometry_type)]
    vertices = np.asarray(geom.vertices(), dtype=float)
    scale = np.asarray(geometry_object.meshScale, dtype=float)
    if np.all(scale != 0.0):  # coal's vertices are scaled; the placement scales again
        vertices = vertices / scale
    faces = np.empty((geom.num_tris, 3), dtype=np.int64)
    for k in range(geom.num_tris):
        tri = geom.tri_indices(k)
        faces[k] = (tri[0], tri[1], tri[2])
    vertices, faces = simplify_mesh(vertices, faces, MAX_TRIANGLES_PER_MESH)
    rgba = geometry_object.meshColor if color is None else color
    material = mg.MeshLambertMaterial(color=_rgb_int(rgba))
    if float(rgba[3]) < 1.0:
        material.transparent = True
        material.opacity = float(rgba[3])
    node.set_object(mg.TriangularMeshGeometry(vertices, faces.astype(np.uint32)), material)
    return True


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
        fid = uam.model.getFrameId(match["link"])
        frame = uam.model.frames[fid]
        obj = pin.GeometryObject(
            f"{match['link']}_missing_mesh",
            frame.parentJoint,
            fid,
            frame.placement,
            coal.Sphere(0.025),
        )
        obj.meshColor = np.array([1.0, 0.0, 1.0, 1.0])
        geom_model.addGeometryObject(obj)
    return geom_model


def static_scene(vis, uam, q0: np.ndarray, scene: dict | None = None):
    """Draw what every view of a run shows: the UAM at ``q0``, the thrust arrow, the tables.

    Args:
        vis: a ``meshcat.Visualizer`` (on a :class:`RecordingWindow` or a server).
        uam: the run's ``uam_pin.UAM``.
        q0: (nq,) configuration to show the UAM at.
        scene: the run's ``summary['scene']`` (``tables``: ``center_world``, ``size`` [m]).

    Returns:
        The visualizer of the UAM (:func:`visualizer_class`; ``joint_nodes()``: the
        nodes that move).
    """
    import meshcat.geometry as mg

    viz = visualizer_class()(uam.model, None, visual_model(uam))
    viz.initViewer(viewer=vis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        viz.loadViewerModel(rootNodeName=ROOT_NODE)
    viz.display(q0)
    _thrust_arrow(vis)
    for i, table in enumerate((scene or {}).get("tables") or [], start=1):
        size = np.asarray(table["size"], dtype=float)
        center = np.asarray(table["center_world"], dtype=float)
        vis[f"scene/table_{i}"].set_object(
            mg.Box(size.tolist()), mg.MeshLambertMaterial(color=COLORS["table"])
        )
        vis[f"scene/table_{i}"].set_transform(translation(center))
    return viz


def _thrust_arrow(vis, shaft: float = 0.8) -> None:
    """Unit arrow along +z of node ``thrust``: a shaft of ``shaft`` and a cone head."""
    import meshcat.geometry as mg

    vis["thrust/shaft"].set_object(
        mg.Cylinder(shaft, 0.008), mg.MeshLambertMaterial(color=COLORS["thrust"])
    )
    vis["thrust/shaft"].set_transform(y_to_z(np.array([0.0, 0.0, shaft / 2])))
    vis["thrust/head"].set_object(
        mg.Cylinder(1.0 - shaft, radiusTop=0.0, radiusBottom=0.025),
        mg.MeshLambertMaterial(color=COLORS["thrust"]),
    )
    vis["thrust/head"].set_transform(y_to_z(np.array([0.0, 0.0, shaft + (1.0 - shaft) / 2])))


def thrust_arrow_length(u, total_mass: float):
    """Length [m] of the thrust arrow for thrust ``u`` [N] (a number or an array):
    ``THRUST_ARROW_AT_HOVER`` at hover (u = m g), at least 1 mm."""
    return np.maximum(THRUST_ARROW_AT_HOVER * u / (total_mass * GRAVITY), 1e-3)


def _decimate_line(points: np.ndarray) -> np.ndarray:
    points = points[np.all(np.isfinite(points), axis=1)]
    step = max(1, int(math.ceil(len(points) / MAX_LINE_POINTS)))
    out = points[::step]
    if len(points) and not np.array_equal(out[-1], points[-1]):
        out = np.vstack([out, points[-1]])
    return out


def draw_line(vis, name: str, points_world: np.ndarray, color: int) -> None:
    """A polyline node ``name`` through ``points_world`` (M, 3) [m] (non-finite points
    dropped, decimated to ``MAX_LINE_POINTS``); nothing if fewer than 2 points remain."""
    import meshcat.geometry as mg

    pts = _decimate_line(np.asarray(points_world, dtype=float))
    if len(pts) < 2:
        return
    vis[name].set_object(
        mg.Line(mg.PointsGeometry(pts.T.astype(np.float32)), mg.LineBasicMaterial(color=color))
    )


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
    import meshcat.geometry as mg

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


def translation(p: np.ndarray) -> np.ndarray:
    """The 4x4 transform that moves by ``p`` (3,) [m]."""
    T = np.eye(4)
    T[:3, 3] = p
    return T


def y_to_z(p: np.ndarray) -> np.ndarray:
    """Transform that turns three.js's y-axis cylinders to the node's z-axis, at p."""
    T = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
    T[:3, 3] = p
    return T
