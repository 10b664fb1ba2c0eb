"""Importing pyvista with VTK's render window chosen first: EGL when rendering offscreen without a display.

Used by every offscreen render (Render3D, target previews, the viewer).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

EGL = "vtkEGLRenderWindow"


def has_display() -> bool:
    """Whether an X or Wayland display is available for an interactive window."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def pyvista(off_screen: bool) -> Any:
    """The pyvista module, with VTK told to render through EGL when off screen and display-less.

    Without this VTK first tries X, prints a warning and only then falls back.
    A window on a display needs an X-backed render window, so the EGL choice
    (set earlier in this process for offscreen work) is dropped for it.
    """
    if off_screen and not has_display():
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", EGL)
    elif not off_screen and os.environ.get("VTK_DEFAULT_OPENGL_WINDOW") == EGL:
        del os.environ["VTK_DEFAULT_OPENGL_WINDOW"]
    import pyvista as pv

    return pv


SKIN = (0.92, 0.78, 0.68)


def polydata(vertices: np.ndarray, triangles: np.ndarray) -> Any:
    """A pyvista PolyData of a triangle mesh."""
    import pyvista as pv

    faces = np.column_stack([np.full(len(triangles), 3), triangles]).ravel()
    return pv.PolyData(np.asarray(vertices, np.float64), faces)


def add_face(plotter: Any, mesh: Any, colours: np.ndarray | None) -> Any:
    """Add a face mesh to a pyvista plotter, smooth shaded, in its vertex colours (N, 3) or skin tone."""
    if colours is None:
        return plotter.add_mesh(mesh, color=SKIN, smooth_shading=True)
    mesh["rgb"] = colours
    return plotter.add_mesh(mesh, scalars="rgb", rgb=True, smooth_shading=True)
