"""3D replay of a run: one self-contained HTML page (meshcat + three.js inlined, no server).

``write_replay(log, path, fps=25, robot=None) -> Path`` draws the robot that ran (the
Robot passed, else the one ``log.meta["robot_source"]`` describes, rebuilt by
``load_robot``) with its own URDF visual meshes: Pinocchio's geometry model of the
Robot's model, URDF and package dirs, drawn by ``pinocchio.visualize.MeshcatVisualizer``
(.dae, .stl and .obj files as meshcat's mesh-file objects, any other mesh coal reads as
its triangles; q of any joint, nq ≠ nv included, through Pinocchio's kinematics), and,
animated over the run, the contact points (orange spheres) and their forces (arrows,
:data:`FORCE_SCALE` m per N; a surface contact's resultant at its centre of pressure,
:func:`force_anchors`), the COM (red sphere, drawn through the robot) and
its projection on the floor (red disc), the ZMP (blue disc) and the support polygon (the
convex hull of the active ground contact points: a yellow fill and outline on the floor).
Play/pause, time scrubbing and playback speed are meshcat's own animation controls (the
"Animations" folder of the panel, top right).

How the page is made offline: meshcat's ``Visualizer.static_html()`` asks its window for
the scene; the stock window is a ZMQ client of a ``meshcat-server`` subprocess (tornado,
localhost ports). :class:`StaticWindow` is a window without a server: it keeps the
commands the visualizer sends (serialized exactly as meshcat does, with msgpack) in a
scene tree and :meth:`StaticWindow.get_scene` returns the page: ``main.min.js`` of the
meshcat package inlined, then every command as base64 decoded and replayed synchronously
(in order, so the animation finds its objects). Nothing is fetched from the network and
no port is opened. The animation is a meshcat ``Animation`` (three.js keyframe tracks:
position/quaternion of every visual, position/scale/visibility of the markers) sampled at
``fps`` frames per second of simulated time.

The page reads ``#t=<seconds>`` in its URL: the replay starts paused at that time (for
screenshots and links to an instant of the run).
"""

from __future__ import annotations

import base64
import html
import json
import warnings
from pathlib import Path

import numpy as np
import umsgpack

from dynstack.summary import GROUND_TOLERANCE, convex_hull_2d

#: Length of a force arrow, m per N (1 mm/N).
FORCE_SCALE = 1e-3
#: Default animation rate, frames per second of simulated time.
DEFAULT_FPS = 25
#: At most this many distinct support polygons are drawn (each one is an object).
MAX_POLYGONS = 64

COLOURS = {
    "com": 0xD62728,       # red
    "zmp": 0x1F77B4,       # blue
    "point": 0xFF7F0E,     # orange
    "force": 0x2CA02C,     # green
    "polygon": 0xFFD700,   # gold
}

# three.js rotations taking the y axis (cylinders) to z: +90° about x.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


# -- a meshcat window without a server ---------------------------------------------------

class _Node:
    __slots__ = ("children", "object", "properties", "transform", "animation")

    def __init__(self):
        self.children: dict[str, _Node] = {}
        self.object = None
        self.properties: list[bytes] = []
        self.transform = None
        self.animation = None

    def find(self, path: list[str]) -> "_Node":
        node = self
        for name in path:
            node = node.children.setdefault(name, _Node())
        return node

    def walk(self):
        yield self
        for child in self.children.values():
            yield from child.walk()


def _modern_mesh_types(data: dict) -> None:
    """meshcat 0.3.2's Python ``MeshGeometry`` still lowers to the deprecated ``_meshfile``
    type (the viewer then warns once per mesh); its viewer reads ``_meshfile_geometry``."""
    if data.get("type") == "set_object" and isinstance(data.get("object"), dict):
        for geometry in data["object"].get("geometries", []):
            if geometry.get("type") == "_meshfile":
                geometry["type"] = "_meshfile_geometry"


class StaticWindow:
    """The window of a ``meshcat.Visualizer`` that records the scene instead of sending it
    to a server: ``meshcat.Visualizer(window=StaticWindow())``; then ``static_html()``.

    The scene tree has the semantics of meshcat's server (``set_object`` replaces the
    object and drops its properties, ``delete`` drops a subtree, the last transform and
    animation of a path win), so the page shows what a live viewer would.
    """

    def __init__(self, title: str = "dynstack replay", header: str = "", script: str = ""):
        self.tree = _Node()
        self.title, self.header, self.script = title, header, script
        self.web_url = None  # no server

    def send(self, command) -> None:
        data = command.lower()
        _modern_mesh_types(data)
        # single precision: 0.1 µm on positions, half the size of the animation
        packed = umsgpack.packb(data, force_float_precision="single")
        path = [name for name in data.get("path", "").split("/") if name]
        kind = data["type"]
        if kind == "set_object":
            node = self.tree.find(path)
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            self.tree.find(path).transform = packed
        elif kind == "set_property":
            self.tree.find(path).properties.append(packed)
        elif kind == "set_animation":
            self.tree.find(path).animation = packed
        elif kind == "delete":
            if path:
                self.tree.find(path[:-1]).children.pop(path[-1], None)
            else:
                self.tree = _Node()
        else:
            raise ValueError(f"meshcat command {kind!r} is not supported by a static page")

    def commands(self) -> list[bytes]:
        """The msgpack commands rebuilding the scene, parents before children, animations last."""
        out, animations = [], []
        for node in self.tree.walk():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations

    def get_scene(self) -> str:
        """The self-contained HTML page of the scene (what ``Visualizer.static_html`` returns)."""
        import meshcat
        main_js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
        if "</script" in main_js.lower():  # would end the inline script early
            raise RuntimeError("meshcat's main.min.js contains '</script': cannot inline it")
        commands = ",\n".join(json.dumps(base64.b64encode(c).decode("ascii"))
                              for c in self.commands())
        return _PAGE.format(title=html.escape(self.title), header=self.header, main_js=main_js,
                            commands=commands, script=self.script)

    # the parts of ViewerWindow's interface a static page cannot have
    def get_image(self):
        raise RuntimeError("a static meshcat window has no browser to capture an image from")

    def open(self):
        raise RuntimeError("a static meshcat window has no server; write static_html() to a file")

    def wait(self):
        return None

    def close(self):
        return None


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; font: 13px sans-serif; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #dynstack-legend {{ position: absolute; left: 8px; top: 8px; padding: 6px 10px;
    background: rgba(255,255,255,0.85); border-radius: 4px; line-height: 1.5; }}
  #dynstack-legend .dot {{ display: inline-block; width: 10px; height: 10px;
    border-radius: 5px; margin-right: 4px; vertical-align: middle; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="dynstack-legend">{header}</div>
<script>
{main_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) bytes[j] = text.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
{script}
</script>
</body>
</html>
"""


# -- the replay of a log -------------------------------------------------------------------

def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Rows of the log shown at 0, 1/fps, 2/fps, ... s after its start (and its last row)."""
    t = np.asarray(t, dtype=float)
    if len(t) == 0:
        return np.zeros(0, dtype=int)
    times = np.arange(0.0, t[-1] - t[0] + 1e-9, 1.0 / fps) + t[0]
    rows = np.minimum(np.searchsorted(t, times - 1e-9), len(t) - 1)
    if rows[-1] != len(t) - 1 and t[-1] - t[rows[-1]] > 0.5 / fps:
        rows = np.append(rows, len(t) - 1)
    return rows


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _rotation_y_to(direction) -> list[float]:
    """three.js quaternion [x, y, z, w] of the shortest rotation taking +y to ``direction``."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    y = np.array([0.0, 1.0, 0.0])
    c = float(y @ d)
    if c < -1 + 1e-12:
        return [1.0, 0.0, 0.0, 0.0]  # 180° about x
    axis = np.cross(y, d)
    q = np.array([axis[0], axis[1], axis[2], 1.0 + c])
    return list(q / np.linalg.norm(q))


def replay_robot(log, robot=None):
    """The Robot the replay of ``log`` draws: ``robot`` when given, else the one
    ``log.meta["robot_source"]`` describes (``load_robot(source["robot"], **rest)``).

    Raises ValueError when neither is there, when ``robot`` is not the log's (its name
    or nq), or when it has no URDF to take the meshes from.
    """
    meta = log.meta
    if robot is None:
        source = meta.get("robot_source")
        if not source:
            raise ValueError(f"cannot replay a log of {meta.get('robot', 'an unnamed robot')!r} "
                             "without its robot: the log has no meta['robot_source'] to "
                             "rebuild it from; pass robot= (the Robot that ran)")
        from dynstack.robot import load_robot

        source = dict(source)
        robot = load_robot(source.pop("robot"), **source)
    elif meta.get("robot") not in (None, robot.name):
        raise ValueError(f"the log is of robot {meta['robot']!r}, the robot passed is "
                         f"{robot.name!r}")
    columns = np.shape(log["q"])[1]
    if columns != robot.nq:
        raise ValueError(f"q has {columns} columns, expected nq = {robot.nq} for {robot.name}")
    if getattr(robot, "urdf_path", None) is None:
        raise ValueError(f"robot {robot.name!r} has no urdf_path: the replay draws the "
                         "URDF's visual meshes")
    return robot


def _visual_model(robot):
    from dynstack.sim.visuals import visual_model
    return visual_model(robot)


def _legend(log, fps: float, n_frames: int) -> str:
    meta = log.meta
    what = " / ".join(str(meta.get(k, "")) for k in ("scenario", "formulation", "solver")
                      if meta.get(k))
    duration = float(log["t"][-1] - log["t"][0]) if len(log) else 0.0

    def dot(colour, text):
        return f'<span class="dot" style="background:#{colour:06x}"></span>{text}'

    return "<br>".join([
        f"<b>{html.escape(what)}</b> on {html.escape(str(meta.get('robot', '')))}",
        f"{duration:.2f} s, {n_frames} frames at {fps:g} fps; "
        "Open Controls &rarr; Animations: play / pause / time",
        dot(COLOURS["com"], "COM (sphere) and its floor projection (disc)"),
        dot(COLOURS["zmp"], "ZMP"),
        dot(COLOURS["point"], "contact points"),
        dot(COLOURS["force"], f"contact forces, {FORCE_SCALE * 1e3:g} mm/N"),
        dot(COLOURS["polygon"], "support polygon"),
    ])


_SCRIPT = """
(function () {{
  viewer.controls.target.set({target_x}, {target_z}, {target_minus_y});
  viewer.controls.update();
  viewer.gui.open();
  viewer.animator.folder.open();
  var match = /[#&]t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (match) {{
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(match[1]));
    viewer.animator.display_progress(parseFloat(match[1]));
  }}
  viewer.set_dirty();
}})();
"""


def build_replay(log, fps: float = DEFAULT_FPS, robot=None):
    """The ``meshcat.Visualizer`` (on a :class:`StaticWindow`) holding the replay of
    ``log``, drawing ``robot`` (default: rebuilt from the log, :func:`replay_robot`)."""
    with warnings.catch_warnings():  # meshcat imports its server: zmq.eventloop deprecation
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
    import meshcat.geometry as g
    import pinocchio as pin
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer

    if len(log) == 0:
        raise ValueError("the log has no cycle to replay")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    robot = replay_robot(log, robot)
    q_log = np.asarray(log["q"], dtype=float)
    rows = frame_indices(log["t"], fps)
    window = StaticWindow()
    vis = meshcat.Visualizer(window=window)

    # the robot, by Pinocchio's own meshcat visualizer
    visual_model = _visual_model(robot)
    viz = MeshcatVisualizer(robot.model, None, visual_model)  # no collision meshes
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName="robot")
    viz.display(q_log[rows[0]])

    # the markers: static objects under nodes whose pose the animation moves
    markers = vis["dynstack"]
    # drawn through the feet (no depth test; transparent objects are drawn last)
    x_ray = dict(transparent=True, opacity=0.9, depthTest=False)
    contacts = log.names("force")
    support = {c: np.asarray(log[f"support/{c}"], dtype=float) for c in contacts
               if f"support/{c}" in log}
    forces = {c: np.asarray(log[f"force/{c}"], dtype=float) for c in contacts}
    anchors = force_anchors(log, contacts)
    for c in contacts:
        for j in range(forces[c].shape[1]):
            markers[f"points/{c}/{j}"].set_object(
                g.Sphere(0.01), g.MeshPhongMaterial(color=COLOURS["point"], **x_ray))
            arrow = markers[f"forces/{c}/{j}/shaft"]
            arrow.set_object(g.Cylinder(1.0, 0.005),
                             g.MeshPhongMaterial(color=COLOURS["force"], **x_ray))
            arrow.set_transform(_translation([0.0, 0.5, 0.0]))  # from the point, along +y
    com = np.asarray(log["com"], dtype=float)
    zmp = np.asarray(log["zmp"], dtype=float) if "zmp" in log else np.full_like(com, np.nan)
    markers["com/ball"].set_object(
        g.Sphere(0.025), g.MeshPhongMaterial(color=COLOURS["com"], **x_ray))
    for name, radius, height in (("zmp", 0.016, 0.004), ("com_floor", 0.011, 0.007)):
        disc = markers[f"{name}/disc"]
        disc.set_object(g.Cylinder(0.003, radius), g.MeshPhongMaterial(
            color=COLOURS["zmp" if name == "zmp" else "com"], **x_ray))
        disc.set_transform(_Y_TO_Z @ _translation([0.0, height, 0.0]))

    # support polygons: one object per distinct hull, shown while it is the support
    polygon_of_row, polygons = _support_polygons(support, rows)
    for k, hull in enumerate(polygons):
        vertices = np.column_stack([hull, np.full(len(hull), 0.002)])
        outline = np.vstack([vertices, vertices[:1]])
        markers[f"support/{k}/outline"].set_object(
            g.Line(g.PointsGeometry(outline.T.astype(np.float32)),
                   g.LineBasicMaterial(color=COLOURS["polygon"], depthTest=False)))
        if len(hull) >= 3:
            faces = np.array([[0, i, i + 1] for i in range(1, len(hull) - 1)])
            markers[f"support/{k}/fill"].set_object(
                g.TriangularMeshGeometry(vertices, faces),
                g.MeshBasicMaterial(color=COLOURS["polygon"], opacity=0.6))

    _draw_footprints(markers, log.meta, g)

    # the animation, one frame per displayed row
    animation = Animation(default_framerate=fps)
    data = viz.data
    visual_data = viz.visual_data
    names = [viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
             for obj in visual_model.geometryObjects]
    scales = [np.asarray(obj.meshScale, dtype=float) for obj in visual_model.geometryObjects]
    for frame, row in enumerate(rows):
        with animation.at_frame(vis, frame) as shot:
            pin.forwardKinematics(robot.model, data, q_log[row])
            pin.updateGeometryPlacements(robot.model, data, visual_model, visual_data)
            for name, scale, placement in zip(names, scales, visual_data.oMg):
                position, quaternion = _pose_as_three(placement.homogeneous, scale)
                shot[name].set_property("position", "vector3", position)
                shot[name].set_property("quaternion", "quaternion", quaternion)
            for c in contacts:
                for j in range(forces[c].shape[1]):
                    point = anchors[c][row, j] if c in anchors else np.full(3, np.nan)
                    force = forces[c][row, j]
                    active = bool(np.isfinite(point).all() and np.isfinite(force).all())
                    _place(shot[f"dynstack/points/{c}/{j}"], point if active else None)
                    length = float(np.linalg.norm(force)) * FORCE_SCALE if active else 0.0
                    node = shot[f"dynstack/forces/{c}/{j}"]
                    if active and length > 1e-4:
                        _place(node, point)
                        node.set_property("quaternion", "quaternion", _rotation_y_to(force))
                        node.set_property("scale", "vector3", [1.0, length, 1.0])
                    else:
                        _place(node, None)
            _place(shot["dynstack/com"], com[row])
            _place(shot["dynstack/com_floor"],
                   [com[row, 0], com[row, 1], 0.0] if np.isfinite(com[row]).all() else None)
            _place(shot["dynstack/zmp"], [zmp[row, 0], zmp[row, 1], 0.0]
                   if np.isfinite(zmp[row, :2]).all() else None)
            for k in range(len(polygons)):
                shot[f"dynstack/support/{k}"].set_property(
                    "visible", "boolean", bool(polygon_of_row[frame] == k))
    vis.set_animation(animation, play=True, repetitions=1)

    target = com[rows[0]] if np.isfinite(com[rows[0]]).all() else np.array([0.0, 0.0, 0.8])
    meta = log.meta
    window.title = f"dynstack replay — {meta.get('scenario', '')} {meta.get('formulation', '')}"
    window.header = _legend(log, fps, len(rows))
    window.script = _SCRIPT.format(target_x=float(target[0]), target_z=0.7 * float(target[2]),
                                   target_minus_y=-float(target[1]))
    # the camera, in meshcat's y-up camera frame (x, z, -y of the world): front-left, 1.3 m up
    vis["/Cameras/default/rotated/<object>"].set_property("position", [1.3, 1.05, 0.95])
    viz.setBackgroundColor("gray")
    return vis


def force_anchors(log, contacts) -> dict[str, np.ndarray]:
    """contact -> (N, k, 3) world points where its k logged forces are drawn: the contact
    points (``support/<c>``) of a point contact; the centre of pressure (``cop/<c>``) of
    a surface contact, whose one logged force is its wrench's resultant
    (``wrench/<c>``). A contact without those columns is left out (not drawn)."""
    anchors = {}
    for c in contacts:
        if f"wrench/{c}" in log and f"cop/{c}" in log:
            anchors[c] = np.asarray(log[f"cop/{c}"], dtype=float)[:, None, :]
        elif f"support/{c}" in log:
            anchors[c] = np.asarray(log[f"support/{c}"], dtype=float)
    return anchors


def _pose_as_three(T: np.ndarray, scale: np.ndarray) -> tuple[list, list]:
    """Position and quaternion [x, y, z, w] that three.js gives the mesh node of pose ``T``
    and mesh scale ``scale`` (what Pinocchio sends is T·diag(scale); three.js decomposes a
    mirrored matrix, det < 0, with a negative x scale): the animation keys must match the
    scale the node keeps from its first transform."""
    A = T[:3, :3] * scale
    s = np.linalg.norm(A, axis=0)
    if np.linalg.det(A) < 0:
        s[0] = -s[0]
    from meshcat.animation import js_quaternion
    R = np.eye(4)
    R[:3, :3] = A / s
    q = js_quaternion(R)
    return [float(x) for x in T[:3, 3]], [float(x) for x in q]


def _place(node, position) -> None:
    """Animation keys of a marker: at ``position`` and visible, or hidden (None)."""
    if position is None:
        node.set_property("visible", "boolean", False)
        return
    node.set_property("visible", "boolean", True)
    node.set_property("position", "vector3", [float(x) for x in position])


FOOTPRINT_COLOUR = 0x555555  # dark grey


def _draw_footprints(markers, meta: dict, geometry) -> None:
    """The planned footprints of a walk (``meta["walk"]["footprints"]``: polygons (k, 2)
    on the ground), as static outlines 1 mm above it; nothing for another scenario."""
    for k, footprint in enumerate(meta.get("walk", {}).get("footprints", [])):
        polygon = np.asarray(footprint["polygon"], dtype=float)
        vertices = np.column_stack([polygon, np.full(len(polygon), 0.001)])
        outline = np.vstack([vertices, vertices[:1]]).T.astype(np.float32)
        markers[f"footprints/{k}"].set_object(geometry.Line(
            geometry.PointsGeometry(outline), geometry.LineBasicMaterial(color=FOOTPRINT_COLOUR)))


def _support_polygons(support: dict, rows) -> tuple[np.ndarray, list[np.ndarray]]:
    """For each displayed row the index of its support polygon (-1: none or off the ground)
    and the distinct polygons (hull vertices (h, 2), rounded to 1 mm)."""
    index = np.full(len(rows), -1)
    polygons: list[np.ndarray] = []
    keys: dict[bytes, int] = {}
    for frame, row in enumerate(rows):
        blocks = [points[row].reshape(-1, 3) for points in support.values()
                  if np.isfinite(points[row]).all()]
        if not blocks:
            continue
        points = np.vstack(blocks)
        if not np.all(np.abs(points[:, 2]) <= GROUND_TOLERANCE):
            continue
        hull = np.round(convex_hull_2d(points[:, :2]), 3)
        key = hull.tobytes()
        if key not in keys:
            if len(polygons) >= MAX_POLYGONS:
                continue
            keys[key] = len(polygons)
            polygons.append(hull)
        index[frame] = keys[key]
    return index, polygons


def write_replay(log, path, fps: float = DEFAULT_FPS, robot=None) -> Path:
    """Write the 3D replay of ``log`` (a :class:`dynstack.log.Log`) to the HTML file ``path``,
    drawing ``robot`` (default: rebuilt from the log, :func:`replay_robot`)."""
    path = Path(path)
    html_text = build_replay(log, fps=fps, robot=robot).static_html()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html_text, encoding="utf-8")
    return path
