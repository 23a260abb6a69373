"""Standalone HTML replay of a run with meshcat: robot, reference and actual paths, looping animation.

meshcat-python's ``static_html()`` asks a zmq server subprocess for the scene. Here a recording window
stands in for that server: it keeps the scene tree the server would keep and writes the same HTML
format (meshcat's viewer JavaScript inlined, every command embedded as a data: URI), so producing a
replay starts no server, opens no port and leaves no process behind. The file opens offline.
"""

from __future__ import annotations

import base64
import importlib.resources
import os
import warnings
from pathlib import Path

import numpy as np

from .results import atomic_write

__all__ = ["RecordingWindow", "build_replay", "write_replay_html", "REPLAY_FPS"]

#: Animation frames per second of simulated time (the replay plays in real time).
REPLAY_FPS = 30


class _Node(dict):
    __slots__ = ("object", "transform", "properties", "animation")

    def __init__(self):
        super().__init__()
        self.object = self.transform = self.animation = None
        self.properties = []


def _walk(node):
    yield node
    for child in node.values():
        yield from _walk(child)


class RecordingWindow:
    """A meshcat ``ViewerWindow`` that records commands instead of sending them to a server."""

    def __init__(self):
        self.tree = _Node()

    def _node(self, path):
        node = self.tree
        for part in path:
            node = node.setdefault(part, _Node())
        return node

    def send(self, command) -> None:
        import umsgpack

        data = command.lower()
        cmd = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        node = self._node(path)
        if cmd == "set_object":
            node.object, node.properties = packed, []
        elif cmd == "set_transform":
            node.transform = packed
        elif cmd == "set_property":
            node.properties.append(packed)
        elif cmd == "set_animation":
            node.animation = packed
        elif cmd == "delete":
            if path:
                parent = self._node(path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = _Node()

    def get_scene(self) -> str:
        """The scene as standalone HTML (the format of meshcat-server's ``get_scene``)."""
        commands = []
        for node in _walk(self.tree):
            for blob in ([node.object] if node.object else []) + node.properties + (
                [node.transform] if node.transform else []
            ) + ([node.animation] if node.animation else []):
                commands.append(
                    'fetch("data:application/octet-binary;base64,{}")\n'
                    "    .then(res => res.arrayBuffer())\n"
                    "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n".format(
                        base64.b64encode(blob).decode("ascii")
                    )
                )
        js = (importlib.resources.files("meshcat") / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
        return (
            "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>nonholo_pin replay</title>\n"
            "<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style>\n"
            "</head>\n<body>\n<div id=\"meshcat-pane\"></div>\n<script>\n" + js + "\n</script>\n<script>\n"
            "var viewer = new MeshCat.Viewer(document.getElementById(\"meshcat-pane\"));\n"
            + "".join(commands)
            + "</script>\n</body>\n</html>\n"
        )

    def close(self) -> None:
        """Nothing to close: no server, no socket."""


def _drawable_xml(robot) -> str:
    """The model's URDF text with every visual drawable: found meshes by absolute path, a missing mesh replaced by the
    link's collision geometry (or a 2 cm box where that is missing too), said once."""
    import copy
    import xml.etree.ElementTree as ET

    root = ET.fromstring(robot.xml.encode("utf-8"))
    source, stand_ins = robot.source, []

    def found(geometry) -> bool:
        mesh = geometry.find("mesh")
        if mesh is None:
            return True
        path = source.resolve(mesh.get("filename", ""))
        if path is not None:
            mesh.set("filename", str(path.resolve()))
        return path is not None

    for link in root.findall("link"):
        collisions = [c for c in link.findall("collision") if c.find("geometry") is not None]
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            if geometry is None or found(geometry):
                continue
            for element in (geometry, visual.find("origin")):
                if element is not None:
                    visual.remove(element)
            usable = next((c for c in collisions if found(copy.deepcopy(c.find("geometry")))), None)
            if usable is not None:
                for element in (usable.find("origin"), usable.find("geometry")):
                    if element is not None:
                        visual.append(copy.deepcopy(element))
                found(visual.find("geometry"))
                stand_ins.append(f"{link.get('name')} (its collision geometry)")
            else:
                ET.SubElement(ET.SubElement(visual, "geometry"), "box", size="0.02 0.02 0.02")
                stand_ins.append(f"{link.get('name')} (a 2 cm box)")
    if stand_ins:
        warnings.warn(f"the HTML replay draws {', '.join(stand_ins)} in place of visual meshes that cannot be found "
                      "(--package-dir DIR finds them)", UserWarning, stacklevel=3)
    return ET.tostring(root, encoding="unicode")


def _geometry_models(robot):
    import pinocchio as pin

    xml = _drawable_xml(robot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        visual = pin.buildGeomFromUrdfString(robot.model, xml, pin.GeometryType.VISUAL)
    return visual


def _ground_height(robot) -> float:
    return float(min(w.centre_base[2] - w.radius for w in robot.wheels))


def write_replay_html(run, path: str | os.PathLike, *, fps: int = REPLAY_FPS) -> Path:
    """Write the run as one standalone HTML file (meshcat viewer inlined, offline, looping replay).

    Parameters
    ----------
    run : TrackingRun
        A finished run (``run.robot`` and ``run.arrays["q"]``, ``["pose"]``, ``["pose_d"]``, ``["t"]``).
    path : path-like
        Output file; written atomically.
    fps : int
        Animation frames per second of simulated time (<= 30); the replay plays in real time.

    Returns
    -------
    Path
    """
    html = build_replay(run, fps=fps).get_scene().encode("utf-8")
    return atomic_write(Path(path), lambda fh: fh.write(html))


def _translation(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def build_replay(run, *, fps: int = REPLAY_FPS) -> RecordingWindow:
    """The replay's meshcat scene, recorded (robot, paths, camera, animation); see write_replay_html."""
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer

    fps = int(min(fps, REPLAY_FPS))
    robot, a = run.robot, run.arrays
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    visual = _geometry_models(robot)
    viz = MeshcatVisualizer(robot.model, visual, visual)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName="robot")

    z = _ground_height(robot) + 1e-3
    for name, xy, color in (("reference", a["pose_d"][:, :2], 0x2EA043), ("actual", a["pose"][:, :2], 0xD62728)):
        pts = np.vstack((xy.T, np.full(len(xy), z))).astype(np.float32)
        vis["paths"][name].set_object(mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=color, linewidth=2)))
    if "waypoints" in a and len(a["waypoints"]):  # a user's path: its waypoints as small blue spheres
        for i, (wx, wy) in enumerate(np.asarray(a["waypoints"])[:, :2]):
            node = vis["paths"]["waypoints"][f"w{i}"]
            node.set_object(mg.Sphere(0.03), mg.MeshLambertMaterial(color=0x1F77B4))
            node.set_transform(_translation(wx, wy, z))
    # Ground at the wheels' contact height (meshcat's own grid sits at z = 0): 1 m grid lines.
    vis["/Grid"].set_property("visible", False)
    xy_all = np.vstack((a["pose"][:, :2], a["pose_d"][:, :2]))
    lo, hi = np.floor(xy_all.min(0)) - 2.0, np.ceil(xy_all.max(0)) + 2.0
    segs = []
    for gx in np.arange(lo[0], hi[0] + 0.5):
        segs += [[gx, lo[1], z - 5e-4], [gx, hi[1], z - 5e-4]]
    for gy in np.arange(lo[1], hi[1] + 0.5):
        segs += [[lo[0], gy, z - 5e-4], [hi[0], gy, z - 5e-4]]
    vis["ground"]["grid"].set_object(
        mg.LineSegments(mg.PointsGeometry(np.array(segs, dtype=np.float32).T), mg.LineBasicMaterial(color=0x9A9A9A))
    )

    # Camera. meshcat 0.3.2's orbit target stays at the viewer's origin, so the scene is shifted to put
    # the middle of the paths there; the camera sits above and behind it (its frame is y-up).
    xy = np.vstack((a["pose"][:, :2], a["pose_d"][:, :2]))
    centre, span = 0.5 * (xy.min(0) + xy.max(0)), float(np.ptp(xy, axis=0).max()) + 1.0
    shift = np.eye(4)
    shift[:3, 3] = -centre[0], -centre[1], -z
    for node in ("robot", "paths", "ground"):
        vis[node].set_transform(shift)
    vis["/Axes"].set_property("visible", False)  # the world axes would now mark the middle, not the origin
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 1.1 * span, 0.55 * span])

    t = a["t"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    n_frames = int(np.floor(t[-1] * fps)) + 1
    anim = Animation(default_framerate=fps)
    viewer = viz.viewer
    try:
        for i in range(n_frames):
            k = min(int(round(i / (fps * dt))), len(t) - 1)
            with anim.at_frame(vis, i) as frame:
                viz.viewer = frame  # record placements into the animation instead of the scene
                viz.display(a["q"][k])
    finally:
        viz.viewer = viewer
    viz.display(a["q"][0])
    vis.set_animation(anim, play=True, repetitions=1_000_000)  # loops "forever"
    return window
