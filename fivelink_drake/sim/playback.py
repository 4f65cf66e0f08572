"""Meshcat playback of a walk: the floating plant's geometry, the ground, a view that follows.

* `add_visualization(builder, hybrid, meshcat)`: a `SceneGraph` holding the geometry of a
  floating plant (``make_floating_plant(scene_graph)``), posed from the hybrid system's
  ``floating_positions`` output through `MultibodyPositionToGeometryPose`, drawn by a
  `MeshcatVisualizer` (illustration role, `PUBLISH_PERIOD`). The plant itself is *not* a system of the
  diagram — `MultibodyPositionToGeometryPose` only needs a finalized plant registered with the
  scene graph, and only its kinematics are used — so the visualisation adds no state and no
  dynamics to the simulation. Meshcat is put in 2-D mode (orthographic, looking along +y at the
  x-z plane, x to the right, z up), a long flat ground line is drawn, and a small `_Follow`
  system keeps the hip in the middle of the view by translating the whole walk scene
  (robot and ground) by -x_hip, live and in the recorded animation.
* `draw_ground(meshcat, samples)`: replaces the flat line by the ground the walk touched,
  from (x, z) samples (`ground_samples(log, terrain)` makes them from a `WalkLog`).
* `write_html(meshcat, path, log, controller=..., terrain=...)`: one self-contained static HTML
  file (``Meshcat.StaticHtml``) that plays the recorded animation with no server; with the
  walk's `WalkLog` it is titled after the walk and captioned with time, step, controller and
  slope, driven by the animation clock (`sim.overlay`).
* `playback_page(...)`: the same page as a string; `notebook_player(page)` shows it inline in a
  Jupyter notebook.
* `quiet_meshcat()`: a `Meshcat` created without its "listening for connections" line (the
  server lives only while the walk is recorded; the HTML file does not need it).

The animation is recorded at `PUBLISH_PERIOD` (30 frames per simulated second): the page's
size is Meshcat's viewer script (about 2.2 MB) plus about 45 kB per second walked.

Meshcat paths: everything lives under ``/drake/walk`` (robot under ``/drake/walk/robot``,
ground at ``/drake/walk/ground``); the follow transform is set on ``/drake/walk``.
"""
from __future__ import annotations

import html
import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import (MeshcatVisualizer, MeshcatVisualizerParams, Rgba, Role, SceneGraph)
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ..model.urdf import make_floating_plant
from .overlay import decorate_html, walk_title

ROOT = "/drake/walk"
ROBOT = f"{ROOT}/robot"
GROUND = f"{ROOT}/ground"
PUBLISH_PERIOD = 1.0 / 30.0  # s; smooth in the browser (it interpolates), half the size of 60 Hz
# Half-width of the 2-D view (m) around the hip, and its vertical extent (m).
VIEW_HALF_WIDTH = 1.1
VIEW_Z = (-0.35, 1.45)
GROUND_RGBA = Rgba(0.45, 0.33, 0.2, 1.0)
GROUND_DEPTH = 0.04  # m, thickness of the drawn ground strip below the surface


def add_visualization(builder, hybrid, meshcat, follow: bool = True,
                      publish_period: float = PUBLISH_PERIOD, model=None) -> MeshcatVisualizer:
    """Wire the walker's geometry into `meshcat`; returns the `MeshcatVisualizer`.

    model: the `model.spec.ModelSpec` whose floating plant is drawn (None: models/rabbit.urdf).
    The returned visualizer keeps references to the scene graph, the plant and the follow
    system (``visualizer.fivelink_plant`` etc.) so they live as long as it does.
    """
    scene_graph = builder.AddSystem(SceneGraph())
    scene_graph.set_name("walk_scene_graph")
    plant = make_floating_plant(scene_graph, model=model)
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
    to_pose.set_name("floating_positions_to_pose")
    builder.Connect(hybrid.GetOutputPort("floating_positions"), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=publish_period,
                                     prefix=ROBOT, delete_on_initialization_event=False)
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    set_2d_view(meshcat)
    draw_ground(meshcat, [(-2.0, 0.0), (200.0, 0.0)])
    follower = None
    if follow:
        follower = builder.AddSystem(_Follow(meshcat, publish_period))
        follower.set_name("meshcat_follow")
        builder.Connect(hybrid.GetOutputPort("floating_positions"), follower.get_input_port())
    visualizer.fivelink_plant, visualizer.fivelink_scene_graph = plant, scene_graph
    visualizer.fivelink_follow = follower
    return visualizer


def set_2d_view(meshcat, half_width: float = VIEW_HALF_WIDTH, z_range=VIEW_Z):
    """Orthographic 2-D view of the world x-z plane, x right, z up, centred on x = 0."""
    meshcat.Set2dRenderMode(X_WC=RigidTransform([0.0, -1.0, 0.0]), xmin=-half_width, xmax=half_width,
                            ymin=z_range[0], ymax=z_range[1])


def draw_ground(meshcat, samples, depth: float = GROUND_DEPTH, rgba: Rgba = GROUND_RGBA, path: str = GROUND):
    """Draw the ground through (x, z) samples (m, world) as a thin filled strip in the x-z plane.

    Samples are sorted by x; the strip's top edge is the ground surface, `depth` m thick.
    Replaces what was drawn at `path` before (the default flat line).
    """
    pts = np.asarray(samples, dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 2:
        raise ValueError("draw_ground needs at least two finite (x, z) samples")
    pts = pts[np.argsort(pts[:, 0], kind="stable")]
    n = len(pts)
    # Vertices: top row (surface) then bottom row, in the plane y = 0.
    top = np.column_stack([pts[:, 0], np.zeros(n), pts[:, 1]])
    bottom = np.column_stack([pts[:, 0], np.zeros(n), pts[:, 1] - depth])
    V = np.vstack([top, bottom]).T
    i = np.arange(n - 1)
    faces = np.vstack([np.column_stack([i, i + n, i + 1]), np.column_stack([i + 1, i + n, i + n + 1])]).T
    meshcat.Delete(path)
    meshcat.SetTriangleMesh(path, V, faces.astype(np.int32), rgba, wireframe=False)
    # The surface line on top, darker, so the contact line reads clearly.
    meshcat.SetLine(f"{path}/surface", top.T, line_width=2.0, rgba=Rgba(0.2, 0.15, 0.1, 1.0))


def ground_samples(log, terrain=None, dx: float = 0.01, margin: float = 2.0) -> np.ndarray:
    """(x, z) samples (m, world) of the ground under a walk's steps.

    Each step's `Ground` comes from the log's trajectory samples when recorded, else from
    ``terrain.ground_for_step(k, stance_foot)``; it is sampled every `dx` m from the step's
    stance foot to the next one. The first ground extends `margin` m behind the start and the
    last one `margin` m past the end.
    """
    grounds = {}
    for s in getattr(log, "samples", []) or []:
        grounds.setdefault(s[2], (tuple(s[3]), s[6]))
    spans = []
    for r in log.records:
        if r.index in grounds:
            foot, g = grounds[r.index]
        elif terrain is not None:
            foot = tuple(r.foot)
            g = terrain.ground_for_step(r.index, foot)
        else:
            continue
        x_end = foot[0] + (r.diagnostics.length if np.isfinite(r.diagnostics.length) else 0.0)
        spans.append((foot[0], max(x_end, foot[0] + dx), g))
    if not spans:
        return np.array([[-margin, 0.0], [margin, 0.0]])
    spans.sort(key=lambda s: s[0])
    out = []
    for k, (a, b, g) in enumerate(spans):
        a = a - margin if k == 0 else a
        b = b + margin if k == len(spans) - 1 else b
        xs = np.linspace(a, b, max(2, int(np.ceil((b - a) / dx)) + 1))
        out.extend((x, g.height(x)) for x in xs)
    return np.array(out)


def draw_walk_ground(meshcat, log, terrain=None):
    """`draw_ground` with `ground_samples(log, terrain)`."""
    draw_ground(meshcat, ground_samples(log, terrain))


def playback_page(meshcat, log=None, controller=None, terrain=None) -> str:
    """``meshcat.StaticHtml()`` (scene and recorded animation, no server needed); with the
    walk's `log`, titled and captioned (`sim.overlay`)."""
    page = meshcat.StaticHtml()
    if log is not None:
        page = decorate_html(page, log, walk_title(log, controller, terrain))
    return page


def write_html(meshcat, path, log=None, controller=None, terrain=None) -> Path:
    """Write `playback_page` to `path` (folders created)."""
    page = playback_page(meshcat, log, controller, terrain)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path


class notebook_player:
    """The playback `page` inline in a Jupyter notebook (an iframe holding the page itself);
    height in px."""

    def __init__(self, page: str, height: int = 420):
        self.page, self.height = page, int(height)

    def _repr_html_(self) -> str:
        return (f'<iframe srcdoc="{html.escape(self.page, quote=True)}" '
                f'style="width:100%;height:{self.height}px;border:1px solid #ccc"></iframe>')


def quiet_meshcat():
    """A `pydrake.geometry.Meshcat` created without its INFO line about the port it listens on."""
    import pydrake.common  # noqa: F401 - makes the "drake" logger's level reach Drake's own logging
    from pydrake.geometry import Meshcat
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        return Meshcat()
    finally:
        logger.setLevel(level)


class _Follow(LeafSystem):
    """Keeps the hip at the view's centre: sets ``/drake/walk`` to a translation by -x_hip.

    Publishes at the visualizer's rate, live and (while Meshcat records) into its animation,
    at the same times as the robot's poses. Reads x_hip from the
    floating positions (the planar joint's x comes first).
    """

    def __init__(self, meshcat, period):
        super().__init__()
        self._meshcat = meshcat
        self.DeclareVectorInputPort("floating_positions", 7)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        self.DeclareInitializationPublishEvent(self._publish)

    def _publish(self, context):
        x_hip = float(self.get_input_port().Eval(context)[0])
        X = RigidTransform([-x_hip, 0.0, 0.0])
        # Recorded into Meshcat's animation (at this time) only while it is recording.
        self._meshcat.SetTransform(ROOT, X, context.get_time())
