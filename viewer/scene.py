"""The viewer's scene: one pyvista plotter, a panel per thing the run holds, all on one frame.

Panels, left to right, as the run has them: the capture (the source frame as a
textured plane, the 2D mesh over it, the feature points), the 3D captured
mesh (stereo), the cartoon frame, the deformed 3D target; below them a chart
of one vertex's trajectory. ``show(t)`` moves every panel to frame ``t`` —
new points, a new texture, new scalars, nothing re-read but that frame's
video images. Colours are fixed over the whole run (the 2nd–98th percentile of
the quantity), so frames compare.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.run_folder import CaptureKeys as K
from nodeflow_capture.pyvista_backend import add_face, polydata
from nodeflow_viewer.run_data import RunData

EDGE, POINTS = (0.25, 0.85, 0.3), (0.9, 0.15, 0.15)
COLOURMAPS = {"error": "plasma", "reprojection": "plasma", "displacement": "viridis", "confidence": "RdYlGn",
              "visibility": "RdYlGn"}


def _plane_points(xy: np.ndarray, z: float) -> np.ndarray:
    """Image px (n, 2; y down) → scene points (n, 3): y turned up, at depth z."""
    return np.column_stack([xy[:, 0], -xy[:, 1], np.full(len(xy), z)])


def _range(values: np.ndarray) -> tuple[float, float]:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(finite, [2, 98])
    return float(lo), float(max(hi, lo + 1e-6))


class ImagePanel:
    """A video frame as a textured plane (image px, y turned up)."""

    def __init__(self, pv: Any, plotter: Any, frames: Any, size: tuple[int, int], title: str):
        self.pv, self.frames = pv, frames
        w, h = size
        plane = pv.Plane(
            center=(w / 2, -h / 2, 0.0),
            direction=(0, 0, 1),
            i_size=w,
            j_size=h,
            i_resolution=1,
            j_resolution=1,
        )
        blank = np.zeros((h, w, 3), np.uint8)
        self.texture_actor = plotter.add_mesh(
            plane, texture=pv.Texture(blank), lighting=False, name=f"{title}-image"
        )
        plotter.add_text(title, position="upper_left", font_size=9, color="black")
        self.size = size

    def fit_camera(self, plotter: Any, aspect: float) -> None:
        """A parallel projection looking down −z that shows the whole image in a panel of this aspect."""
        w, h = self.size
        plotter.camera_position = [(w / 2, -h / 2, 1000.0), (w / 2, -h / 2, 0.0), (0.0, 1.0, 0.0)]
        plotter.camera.parallel_projection = True
        plotter.camera.parallel_scale = 0.52 * max(h, w / aspect)
        plotter.reset_camera_clipping_range()

    def show_image(self, index: int) -> None:
        image = self.frames[index] if self.frames is not None else None
        if image is None:
            image = np.zeros((self.size[1], self.size[0], 3), np.uint8)
        self.texture_actor.texture = self.pv.Texture(np.ascontiguousarray(image[:, :, ::-1]))


class CapturePanel(ImagePanel):
    """The source frame, the tracked 2D mesh (optionally coloured) and the feature points."""

    def __init__(self, pv: Any, plotter: Any, run: RunData, scalars: str | None):
        capture = run.capture
        vertices = capture[K.VERTICES]
        size = (
            run.source.size
            if run.source is not None
            else (int(np.nanmax(vertices[..., 0]) * 1.2), int(np.nanmax(vertices[..., 1]) * 1.2))
        )
        super().__init__(pv, plotter, run.source, size, "capture")
        self.run, self.vertices = run, vertices
        self.features = capture[K.FEATURE_INDEX] if K.FEATURE_INDEX in capture else np.arange(0)
        first = vertices[run.first_valid] if run.first_valid is not None else np.zeros_like(vertices[0])
        self.mesh = polydata(_plane_points(np.nan_to_num(first), 1.0), capture[K.TRIANGLES])
        self.values = run.capture_scalars.get(scalars) if scalars else None
        if self.values is not None:
            self.mesh.point_data[scalars] = np.nan_to_num(self.values[0], nan=0.0)
            self.surface = plotter.add_mesh(
                self.mesh,
                scalars=scalars,
                cmap=COLOURMAPS.get(scalars, "viridis"),
                clim=_range(self.values),
                opacity=0.65,
                lighting=False,
                scalar_bar_args={
                    "title": scalars,
                    "vertical": True,
                    "position_x": 0.86,
                    "position_y": 0.1,
                    "height": 0.6,
                    "width": 0.08,
                    "color": "black",
                },
            )
        else:
            self.surface = None
        self.edges = plotter.add_mesh(self.mesh, style="wireframe", color=EDGE, line_width=1, lighting=False)
        self.points = pv.PolyData(_plane_points(np.nan_to_num(first[self.features]), 2.0))
        self.point_actor = plotter.add_mesh(
            self.points, color=POINTS, point_size=6, render_points_as_spheres=True, lighting=False
        )
        self.status = plotter.add_text("", position="lower_left", font_size=9, color="black")
        self.picked = 0
        self.marker = pv.PolyData(_plane_points(np.nan_to_num(first[:1]), 3.0))
        self.marker_actor = plotter.add_mesh(
            self.marker, color=(1.0, 0.85, 0.0), point_size=12, render_points_as_spheres=True, lighting=False
        )
        self.layers = {
            "edges": [self.edges],
            "points": [self.point_actor, self.marker_actor],
            "texture": [self.texture_actor],
            "surface": [self.surface] if self.surface is not None else [],
        }

    def show(self, t: int) -> None:
        self.show_image(int(self.run.capture[K.FRAME_INDEX][t]) if self.run.source_is_input else t)
        valid = bool(self.run.valid[t])
        if valid:
            self.mesh.points = _plane_points(self.vertices[t], 1.0)
            self.points.points = _plane_points(self.vertices[t][self.features], 2.0)
            self.marker.points = _plane_points(self.vertices[t][self.picked : self.picked + 1], 3.0)
            if self.values is not None:
                name = self.mesh.point_data.active_scalars_name
                self.mesh.point_data[name] = np.nan_to_num(self.values[t], nan=0.0)
        self.status.SetText(0, f"frame {t} / {self.run.frames - 1}" + ("" if valid else "   no face"))


class Target3DPanel:
    """The deformed 3D target, with its vertex colours (or its displacement from rest)."""

    def __init__(self, pv: Any, plotter: Any, run: RunData, scalars: str | None):
        data = run.target3d
        self.run, self.vertices, self.rest = run, data["vertices"], data["rest"]
        self.mesh = polydata(self.rest, data["triangles"])
        self.colour_by = "displacement" if scalars == "displacement" or "colours" not in data else None
        if self.colour_by:
            moved = np.linalg.norm(np.nan_to_num(self.vertices - self.rest[None]), axis=2)
            self.values = moved
            self.mesh.point_data["displacement"] = moved[0]
            self.actor = plotter.add_mesh(
                self.mesh,
                scalars="displacement",
                cmap="viridis",
                clim=_range(moved),
                smooth_shading=True,
                scalar_bar_args={"title": "displacement", "vertical": True},
            )
        else:
            self.actor = add_face(plotter, self.mesh, data["colours"])
        plotter.add_text("3D target", position="upper_left", font_size=9, color="black")
        plotter.camera_position = "xy"
        plotter.camera.azimuth = 20
        plotter.camera.elevation = 8
        self.layers = {"surface": [self.actor]}

    def show(self, t: int) -> None:
        valid = bool(self.run.target3d["valid"][t])
        self.mesh.points = np.asarray(self.vertices[t] if valid else self.rest, np.float64)
        if self.colour_by:
            self.mesh.point_data["displacement"] = self.values[t]


class Capture3DPanel:
    """The stereo capture's 3D mesh (vertices3d), coloured by reprojection error when the run has it."""

    def __init__(self, pv: Any, plotter: Any, run: RunData):
        capture = run.capture
        self.run, self.vertices = run, capture[K.VERTICES3D]
        first = np.nan_to_num(self.vertices[run.first_valid or 0])
        self.mesh = polydata(first * [1, -1, -1], capture[K.TRIANGLES])
        self.values = capture.get("reprojection_error")
        if self.values is not None:
            self.mesh.point_data["reprojection"] = np.nan_to_num(self.values[0])
            self.actor = plotter.add_mesh(
                self.mesh,
                scalars="reprojection",
                cmap="plasma",
                clim=_range(self.values),
                show_edges=True,
                scalar_bar_args={"title": "reprojection px"},
            )
        else:
            self.actor = plotter.add_mesh(self.mesh, color=(0.8, 0.8, 0.9), show_edges=True)
        plotter.add_text("3D capture", position="upper_left", font_size=9, color="black")
        plotter.camera_position = "xy"
        plotter.camera.azimuth = 30
        plotter.camera.elevation = 10
        self.layers = {"surface": [self.actor]}

    def show(self, t: int) -> None:
        if self.run.valid[t]:
            self.mesh.points = self.vertices[t] * [1, -1, -1]
            if self.values is not None:
                self.mesh.point_data["reprojection"] = np.nan_to_num(self.values[t])
        self.actor.SetVisibility(bool(self.run.valid[t]))


class CartoonPanel(ImagePanel):
    """The cartoon frame (cartoon.mp4)."""

    def __init__(self, pv: Any, plotter: Any, run: RunData):
        super().__init__(pv, plotter, run.cartoon, run.cartoon.size, "cartoon")
        self.layers = {"texture": [self.texture_actor]}

    def show(self, t: int) -> None:
        self.show_image(t)


class TrajectoryChart:
    """x, y (and z) of one vertex over the run, from its first position; the current frame marked."""

    def __init__(self, pv: Any, plotter: Any, run: RunData, vertex: int):
        self.pv, self.run = pv, run
        self.chart = pv.Chart2D(x_label="frame", y_label="offset")
        plotter.add_chart(self.chart)
        self.lines: list[Any] = []
        self.marker = None
        self.pick(vertex)

    def pick(self, vertex: int) -> None:
        capture = self.run.capture
        source = capture[K.VERTICES3D] if "vertices3d" in capture else capture[K.VERTICES]
        vertex = int(np.clip(vertex, 0, source.shape[1] - 1))
        self.vertex = vertex
        track = source[:, vertex].astype(np.float64)
        first = np.flatnonzero(np.isfinite(track[:, 0]))
        track = track - (track[first[0]] if len(first) else 0.0)
        self.chart.clear()
        frames = np.arange(self.run.frames, dtype=np.float64)
        for axis, colour in zip(range(track.shape[1]), ("r", "g", "b"), strict=False):
            self.chart.line(frames, np.nan_to_num(track[:, axis]), color=colour, width=2.0, label="xyz"[axis])
        finite = track[np.isfinite(track)]
        self.span = (float(finite.min()) - 0.1, float(finite.max()) + 0.1) if finite.size else (-1.0, 1.0)
        self.marker = self.chart.line([0.0, 0.0], list(self.span), color="k", width=1.0)
        self.chart.title = (
            f"vertex {vertex}: offset from its first position ({'mm' if track.shape[1] == 3 else 'px'})"
        )
        self.chart.x_range = [0.0, max(float(self.run.frames - 1), 1.0)]
        self.chart.y_range = list(self.span)

    def show(self, t: int) -> None:
        self.marker.update([float(t), float(t)], list(self.span))


class Scene:
    """Every panel of a run in one plotter, on one frame.

    Parameters
    ----------
    pv : module
        pyvista (from :func:`nodeflow_capture.pyvista_backend.pyvista`).
    run : RunData
    off_screen : bool
    scalars : str or None
        Colour the capture mesh by this per-vertex quantity (``error``,
        ``confidence``, ``visibility``, ``displacement``, ``reprojection``); None: plain edges.
    vertex : int or None
        The vertex whose trajectory the chart shows (default: the nose tip feature point).
    panel_size : (int, int)
        Width and height of one panel, px.
    multi_samples : int
        Anti-aliasing samples (0: none). Software OpenGL (no GPU) renders about
        twice as fast without, which is what ``--movie`` uses.
    """

    def __init__(
        self,
        pv: Any,
        run: RunData,
        off_screen: bool,
        scalars: str | None = None,
        vertex: int | None = None,
        panel_size: tuple[int, int] = (480, 400),
        multi_samples: int = 4,
    ):
        self.pv, self.run = pv, run
        kinds = []
        if run.capture is not None:
            kinds.append("capture")
            if "vertices3d" in run.capture:
                kinds.append("capture3d")
        if run.cartoon is not None:
            kinds.append("cartoon")
        if run.target3d is not None:
            kinds.append("target3d")
        chart = run.capture is not None
        n = len(kinds)
        if not n:
            raise InputError(f"{run.folder}: nothing to show — it has retarget.npz but none of capture.npz, "
                            "cartoon.mp4, target3d.npz")
        width, height = panel_size
        kwargs: dict[str, Any] = {"off_screen": off_screen, "border": False}
        if chart:
            kwargs.update(
                shape=(2, n),
                row_weights=[3, 1],
                groups=[(1, np.s_[:])],
                window_size=[width * n, height + height // 3],
            )
        else:
            kwargs.update(shape=(1, n), window_size=[width * n, height])
        self.plotter = pv.Plotter(**kwargs)
        self.plotter.ren_win.SetMultiSamples(multi_samples)
        self.plotter.set_background("white")
        self.panels: list[Any] = []
        for i, kind in enumerate(kinds):
            self.plotter.subplot(0, i)
            if kind == "capture":
                panel = CapturePanel(pv, self.plotter, run, scalars)
            elif kind == "capture3d":
                panel = Capture3DPanel(pv, self.plotter, run)
            elif kind == "cartoon":
                panel = CartoonPanel(pv, self.plotter, run)
            else:
                panel = Target3DPanel(pv, self.plotter, run, scalars)
            if isinstance(panel, ImagePanel):
                panel.fit_camera(self.plotter, width / height)
            else:
                self.plotter.reset_camera()
            self.panels.append(panel)
        self.chart = None
        if chart:
            self.plotter.subplot(1, 0)
            features = run.capture.get("feature_index")
            default = int(features[30]) if features is not None and len(features) > 30 else 0
            self.chart = TrajectoryChart(pv, self.plotter, run, default if vertex is None else vertex)
            self.panels[0].picked = self.chart.vertex
        self.frame = 0
        self.hidden: set[str] = set()
        self.show(0)

    def show(self, t: int) -> None:
        """Move every panel to frame ``t`` (clipped to the run)."""
        t = int(np.clip(t, 0, self.run.frames - 1))
        self.frame = t
        for panel in self.panels:
            panel.show(t)
        if self.chart is not None:
            self.chart.show(t)
        self._apply_layers()

    def toggle(self, layer: str) -> None:
        """Show or hide a layer (``edges``, ``points``, ``texture``, ``surface``) in every panel."""
        self.hidden ^= {layer}
        self._apply_layers()

    def _apply_layers(self) -> None:
        for panel in self.panels:
            for layer, actors in getattr(panel, "layers", {}).items():
                for actor in actors:
                    visible = layer not in self.hidden
                    if isinstance(panel, CapturePanel) and layer != "texture":
                        visible = visible and bool(self.run.valid[self.frame])
                    actor.SetVisibility(visible)

    def image(self) -> np.ndarray:
        """(H, W, 3) uint8 BGR of the current frame."""
        self.plotter.render()
        return np.ascontiguousarray(self.plotter.screenshot(return_img=True)[:, :, ::-1])

    def screenshot(self, path: str) -> None:
        cv2.imwrite(str(path), self.image())

    def pick(self, vertex: int) -> None:
        """Follow capture vertex ``vertex``: its trajectory in the chart, a marker on the mesh."""
        if self.chart is None:
            return
        self.chart.pick(vertex)
        self.panels[0].picked = self.chart.vertex
        self.show(self.frame)

    def pick_nearest(self, point: np.ndarray) -> int | None:
        """The capture vertex nearest to a picked scene point (capture panel coordinates), if any."""
        if self.run.capture is None or not self.run.valid[self.frame]:
            return None
        xy = self.run.capture[K.VERTICES][self.frame]
        gap = np.linalg.norm(xy - [point[0], -point[1]], axis=1)
        return int(np.nanargmin(gap))

    def close(self) -> None:
        self.plotter.close()
