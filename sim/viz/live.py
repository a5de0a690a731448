"""Live meshcat views on loopback: ``uam replay DIR`` and ``uam run ... --live``.

- ``MeshcatServer``: meshcat's ZMQ/websocket bridge in a child process that we
  own, bound to 127.0.0.1 only. A busy port falls back to the next free one
  (printed); when none of ``PORT_TRIES`` ports is free, ``UamError``.
- ``serve_run(run_dir)``: loads a run folder, sends its scene and animation
  (the same commands as ``replay.html``, see ``sim.viz.replay``), prints the URL and
  plays it until Ctrl-C.
- ``LiveView``: streams a running simulation. The simulator calls
  ``update(t, q, extras)`` every step; the call only compares clocks and, at most
  ``fps`` times per wall-clock second, hands a copy of the state to a background
  thread that does the forward kinematics and the socket traffic. With
  ``realtime=True`` it also sleeps so that simulated time does not run ahead of
  the wall clock; with ``realtime=False`` it never blocks. A headless run has no
  LiveView and pays nothing.
"""

from __future__ import annotations

import atexit
import os
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time
import webbrowser
from pathlib import Path

import numpy as np
import pinocchio as pin

from sim.viz.replay import build_scene, load_run_folder
from sim.viz.scene import (
    COLORS,
    THRUST_ARROW_AT_HOVER,
    draw_line,
    node_path,
    recording_viewer,
    stage,
    static_scene,
    thrust_arrow_length,
)
from uam_pin.errors import UamError

__all__ = ["MeshcatServer", "serve_run", "LiveView", "DEFAULT_WEB_PORT", "PORT_TRIES"]

#: First port tried for the web page (meshcat's default).
DEFAULT_WEB_PORT = 7000
#: First port tried for the ZMQ command socket (meshcat's default).
DEFAULT_ZMQ_PORT = 6000
#: How many consecutive ports are tried before giving up.
PORT_TRIES = 20

HOST = "127.0.0.1"


def _port_is_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((HOST, port))
        except OSError:
            return False
    return True


def _free_port(first: int, what: str, explicit: bool) -> int:
    if not (1 <= first <= 65535 - PORT_TRIES):
        raise UamError(f"{what} port {first} is out of range (1..{65535 - PORT_TRIES})")
    for port in range(first, first + PORT_TRIES):
        if _port_is_free(port):
            if port != first and explicit:
                print(f"port {first} is busy; using {port}", file=sys.stderr)
            return port
    raise UamError(
        f"no free {what} port on {HOST} in {first}..{first + PORT_TRIES - 1}; "
        "stop the other meshcat servers or pass another --port"
    )


class MeshcatServer:
    """meshcat's server (``meshcat.servers.zmqserver``) on 127.0.0.1, in a child process.

    Args:
        port: web port; None tries 7000, 7001, ...; a busy port falls back to the
            next free one.

    Attributes:
        url: the page to open, ``http://127.0.0.1:<port>/static/``.
        port: the web port actually used.
    """

    def __init__(self, port: int | None = None, timeout_s: float = 20.0) -> None:
        import zmq

        web_first = DEFAULT_WEB_PORT if port is None else int(port)
        zmq_first = DEFAULT_ZMQ_PORT
        error = ""
        for _attempt in range(4):  # another process may grab a port we found free
            self.port = _free_port(web_first, "web", True)
            zmq_port = _free_port(zmq_first, "zmq", False)
            ok, error = self._start(zmq_port, timeout_s)
            if ok:
                break
            web_first, zmq_first = self.port + 1, zmq_port + 1
        else:
            raise UamError(f"the meshcat server did not start on {HOST}:{self.port}: {error}")
        self.zmq_url = f"tcp://{HOST}:{zmq_port}"
        self.url = f"http://{HOST}:{self.port}/static/"
        self._lock = threading.Lock()
        self._ctx = zmq.Context.instance()
        self._sock = self._ctx.socket(zmq.REQ)
        self._sock.setsockopt(zmq.RCVTIMEO, int(timeout_s * 1000))
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.connect(self.zmq_url)
        atexit.register(self.close)  # never leave a server behind (it has its own session)

    def _start(self, zmq_port: int, timeout_s: float) -> tuple[bool, str]:
        """Start the bridge child; (True, "") once it serves, else (False, why)."""
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])  # the project root (sim/viz/live.py)
        env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
        self._stderr = tempfile.TemporaryFile()
        self._proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "sim.viz.live", "--bridge", str(self.port),
             str(zmq_port)],
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            bufsize=0,  # unbuffered: select() must see every line still unread
            env=env,
            start_new_session=True,
        )
        deadline = time.monotonic() + timeout_s
        line = b""
        while b"web_url=" not in line:
            left = deadline - time.monotonic()
            ready = select.select([self._proc.stdout], [], [], max(left, 0.0))[0]
            line = self._proc.stdout.readline() if ready else b""
            if self._proc.poll() is not None or time.monotonic() > deadline:
                self._stop_process()
                self._stderr.seek(0)
                tail = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
                why = tail[-1] if tail else f"exit code {self._proc.returncode}"
                return False, why
        self._proc.stdout.close()
        return True, ""

    def send(self, command: dict) -> None:
        """Send one lowered meshcat command (a dict with ``type`` and ``path``)."""
        import umsgpack
        import zmq

        with self._lock:
            if self._sock is None:
                raise UamError(f"the meshcat server at {self.url} is closed")
            try:
                self._sock.send_multipart(
                    [
                        command["type"].encode("utf-8"),
                        command.get("path", "").encode("utf-8"),
                        umsgpack.packb(command),
                    ]
                )
                self._sock.recv()
            except zmq.ZMQError as exc:
                raise UamError(f"the meshcat server at {self.url} stopped answering") from exc

    def get_scene_html(self) -> str:
        """The server's current scene as one static HTML page (meshcat ``get_scene``)."""
        with self._lock:
            self._sock.send(b"get_scene")
            return self._sock.recv().decode("utf-8")

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    def _stop_process(self) -> None:
        if getattr(self, "_proc", None) is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()

    def close(self) -> None:
        """Stop the server process and close the socket."""
        sock = getattr(self, "_sock", None)
        if sock is not None:
            sock.close(linger=0)
            self._sock = None
        self._stop_process()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve_run(
    run_dir: str | Path,
    port: int | None = None,
    fps: float = 30.0,
    block: bool = True,
    open_browser: bool = False,
) -> MeshcatServer:
    """Serve a run folder on a local meshcat server and play its replay.

    Args:
        run_dir: a folder written by ``uam run`` (``result.npz`` ...).
        port: web port (None: first free from 7000).
        fps: animation frame rate [1/s].
        block: serve until Ctrl-C, then stop the server; False returns the running
            server (the caller closes it).
        open_browser: open the URL in the default browser.

    Returns:
        The ``MeshcatServer`` (already closed when ``block``).

    Raises:
        UamError: not a run folder, or no free port.
    """
    uam, arrays, summary, _config = load_run_folder(run_dir)
    commands, info = build_scene(uam, arrays, summary=summary, fps=fps, play=True)
    server = MeshcatServer(port)
    try:
        for command in commands:
            server.send(command)
    except BaseException:
        server.close()
        raise
    print(
        f"replay of {Path(run_dir)} ({info['duration']:.1f} s at {fps:g} fps): open {server.url}"
        + ("  (Ctrl-C to stop)" if block else ""),
        flush=True,
    )
    if open_browser:
        webbrowser.open(server.url, new=2)
    if not block:
        return server
    try:
        while server.alive:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return server


class LiveView:
    """Stream a running simulation to a meshcat server (loopback).

    Args:
        uam: the simulated ``uam_pin.UAM``.
        port: web port of a new server (ignored when ``server`` is given).
        realtime: pace the simulation to the wall clock (sleeps in ``update``);
            False: as fast as possible, ``update`` never blocks.
        fps: largest number of frames sent per wall-clock second.
        scene: optional ``summary['scene']`` dict (tables, cube size).
        server: an existing ``MeshcatServer`` to draw into (not closed by ``close``).

    The simulator calls ``update(t, q, extras)`` (or the view itself) with ``q``
    the Pinocchio configuration (nq,) and optional extras ``thrust`` (or ``u``)
    [N] and ``payload_world`` (7,) [xyz m, quat xyzw]. ``reference_world`` (M, 3)
    [m] draws the reference path.
    """

    def __init__(
        self,
        uam,
        port: int | None = None,
        realtime: bool = True,
        fps: float = 30.0,
        scene: dict | None = None,
        server: MeshcatServer | None = None,
        reference_world: np.ndarray | None = None,
    ) -> None:
        if not (np.isfinite(fps) and fps > 0):
            raise UamError(f"LiveView: fps must be positive, got {fps}")
        self._owns_server = server is None
        self.server = server if server is not None else MeshcatServer(port)
        self.url = self.server.url
        self.realtime = bool(realtime)
        self.period_s = 1.0 / float(fps)
        self.uam = uam
        # Static scene: the robot, the thrust arrow and, if given, the tables.
        window, vis = recording_viewer()
        q0 = uam.neutral_q()
        viz = static_scene(vis, uam, q0, scene)
        if reference_world is not None and len(reference_world) > 1:
            draw_line(vis, "paths/reference", reference_world, COLORS["reference"])
        span = [np.asarray(q0[:3])[None], np.array([[1.5, 1.5, 1.5], [-1.5, -1.5, 0.0]])]
        span += [
            np.asarray(tb["center_world"], float)[None] for tb in (scene or {}).get("tables") or []
        ]
        if reference_world is not None:
            span.append(np.asarray(reference_world, float).reshape(-1, 3))
        stage(vis, np.vstack(span), look_at_origin=True)
        for command in window.commands:
            self.server.send(command)
        self._joint_paths = [(j, node_path(node)) for j, node in viz.joint_nodes()]
        # The cube is drawn when its first pose arrives (extras["payload_world"]).
        self._cube_size = float((scene or {}).get("cube_size", 0.1))
        self._cube_drawn = False
        self._data = uam.model.createData()
        self._flown: list[np.ndarray] = []
        self._last_line_wall = 0.0
        # Hand-over slot between the simulation thread and the sender thread.
        self._cond = threading.Condition()
        self._slot = None
        self._sent_seq = 0
        self._seq = 0
        self._closing = False
        self._error: BaseException | None = None
        self._last_push_wall = -np.inf
        self._wall0 = None
        self._t0 = 0.0
        self.frames_sent = 0
        self._thread = threading.Thread(target=self._run, name="uam-live-view", daemon=True)
        self._thread.start()

    def __call__(self, t: float, q: np.ndarray, extras: dict | None = None) -> None:
        """Same as ``update`` (the simulator calls ``live(t, q, extras)``)."""
        self.update(t, q, extras)

    # ------------------------------------------------------------ simulation thread

    def update(self, t: float, q: np.ndarray, extras: dict | None = None) -> None:
        """Offer the state at simulated time ``t`` [s]; cheap unless a frame is due.

        If the server stops answering, the view says so once on stderr and turns
        itself off; the simulation goes on (a viewer never ends a run).
        """
        if self._error is not None:
            return
        now = time.monotonic()
        if self.realtime:
            if self._wall0 is None:
                self._wall0, self._t0 = now, float(t)
            ahead = (float(t) - self._t0) - (now - self._wall0)
            if ahead > 1e-3:
                time.sleep(ahead)
                now = time.monotonic()
        if now - self._last_push_wall < self.period_s:
            return
        self._last_push_wall = now
        with self._cond:
            self._seq += 1
            self._slot = (self._seq, float(t), np.array(q, dtype=float), dict(extras or {}))
            self._cond.notify()

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until the latest offered state has been sent. Returns True if it was."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._sent_seq < self._seq and self._error is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return self._error is None

    def close(self) -> None:
        """Send the last state, stop the sender thread and (if owned) the server."""
        self.flush(2.0)
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        self._thread.join(timeout=5)
        if self._owns_server:
            self.server.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ sender thread

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._slot is None and not self._closing:
                    self._cond.wait()
                if self._slot is None and self._closing:
                    return
                seq, t, q, extras = self._slot
                self._slot = None
            try:
                self._send_state(t, q, extras)
            except Exception as exc:  # the view turns off; the run goes on
                self._error = exc
                print(f"live view stopped: {exc}", file=sys.stderr, flush=True)
                with self._cond:
                    self._cond.notify_all()
                return
            with self._cond:
                self._sent_seq = seq
                self._cond.notify_all()

    def _send_state(self, t: float, q: np.ndarray, extras: dict) -> None:
        import meshcat.geometry as mg
        from meshcat.commands import SetObject
        from meshcat.path import Path as McPath

        if not np.all(np.isfinite(q)):
            return
        pin.forwardKinematics(self.uam.model, self._data, q)
        for j, path in self._joint_paths:
            T = self._data.oMi[j].homogeneous
            self.server.send({"type": "set_transform", "path": path, "matrix": _matrix(T)})
        base = np.eye(4)
        base[:3, :3] = pin.Quaternion(q[3:7]).toRotationMatrix()
        base[:3, 3] = q[:3]
        u = extras.get("thrust", extras.get("u"))
        length = THRUST_ARROW_AT_HOVER
        if u is not None and np.isfinite(u):
            length = float(thrust_arrow_length(float(u), self.uam.total_mass))
        self.server.send(
            {
                "type": "set_transform",
                "path": node_path("thrust"),
                "matrix": _matrix(base @ np.diag([1.0, 1.0, length, 1.0])),
            }
        )
        payload = extras.get("payload_world")
        if payload is not None and not self._cube_drawn:
            c = self._cube_size
            box = mg.Mesh(mg.Box([c, c, c]), mg.MeshLambertMaterial(color=COLORS["cube"]))
            self.server.send(SetObject(box, path=McPath(("meshcat", "scene", "cube"))).lower())
            self._cube_drawn = True
        if payload is not None:
            P = np.eye(4)
            P[:3, :3] = pin.Quaternion(np.asarray(payload[3:7], dtype=float)).toRotationMatrix()
            P[:3, 3] = payload[:3]
            self.server.send(
                {"type": "set_transform", "path": node_path("scene/cube"), "matrix": _matrix(P)}
            )
        self._flown.append(np.array(q[:3]))
        now = time.monotonic()
        if now - self._last_line_wall > 1.0 and len(self._flown) > 1:
            self._last_line_wall = now
            pts = np.array(self._flown[-4000:], dtype=np.float32).T
            line = mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=COLORS["flown"]))
            self.server.send(SetObject(line, path=McPath(("meshcat", "paths", "flown"))).lower())
        self.frames_sent += 1


def _matrix(T: np.ndarray) -> list[float]:
    """Column-major 4x4 as meshcat's ``set_transform`` expects."""
    return [float(x) for x in np.asarray(T).T.reshape(-1)]


def _bridge_main(port: int, zmq_port: int) -> None:
    """Child-process entry: meshcat's bridge, listening on 127.0.0.1 only."""
    import tornado.web
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class NoFavicon(tornado.web.RequestHandler):
        def get(self):  # a browser asks for it; 204 instead of a 404 console error
            self.set_status(204)

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda p, **kw: listen(p, address=HOST, **kw)
            app.add_handlers(r".*", [(r"/favicon.ico", NoFavicon)])
            return app

    bridge = LoopbackBridge(zmq_url=f"tcp://{HOST}:{zmq_port}", host=HOST, port=port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (the bridge prints; nobody reads)
    _end_with_parent()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def _end_with_parent(period_ms: int = 500) -> None:
    """Exit once the process that started the bridge is gone (it runs in a session of
    its own, so a terminal's Ctrl-C does not reach it, and a parent killed by SIGTERM
    or SIGKILL cannot stop it): reparenting changes ``os.getppid()``."""
    import tornado.ioloop

    parent = os.getppid()

    def check() -> None:
        if os.getppid() != parent:
            os._exit(0)

    tornado.ioloop.PeriodicCallback(check, period_ms).start()


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--bridge":
        _bridge_main(int(sys.argv[2]), int(sys.argv[3]))
    else:
        print("usage: python -m sim.viz.live --bridge WEB_PORT ZMQ_PORT", file=sys.stderr)
        sys.exit(2)
