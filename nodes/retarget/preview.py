"""Pictures of a target with its landmarks numbered, to check a landmark file or map by eye."""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.retarget.targets import Target2D, Target3D


def _numbered(image: np.ndarray, points: np.ndarray) -> np.ndarray:
    out = image.copy()
    scale = max(image.shape[:2]) / 512
    for i, (x, y) in enumerate(np.asarray(points, np.float64)):
        centre = (round(x), round(y))
        cv2.circle(out, centre, max(2, round(3 * scale)), (40, 40, 230), -1, cv2.LINE_AA)
        cv2.putText(out, str(i), (centre[0] + 4, centre[1] - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.33 * scale,
                    (20, 20, 20), 1, cv2.LINE_AA)
    return out


def preview_2d(target: Target2D) -> np.ndarray:
    """(H, W, 3) BGR: the target image with its markup points numbered."""
    return _numbered(target.image, target.landmarks)


def preview_3d(target: Target3D, size: int = 640) -> np.ndarray:
    """(size, size, 3) BGR: the mesh seen from the front, its markup points numbered."""
    from nodeflow_capture.pyvista_backend import add_face, polydata, pyvista

    plotter = pyvista(True).Plotter(off_screen=True, window_size=[size, size])
    plotter.set_background("white")
    add_face(plotter, polydata(target.vertices, target.triangles), target.colours)
    plotter.camera_position = "xy"
    plotter.reset_camera()
    plotter.render()
    image = np.ascontiguousarray(plotter.screenshot(return_img=True)[:, :, ::-1])
    renderer = plotter.renderer
    pixels = []
    for point in target.landmarks:
        renderer.SetWorldPoint(*point, 1.0)
        renderer.WorldToDisplay()
        x, y, _ = renderer.GetDisplayPoint()
        pixels.append((x, size - 1 - y))
    plotter.close()
    return _numbered(image, np.array(pixels))
