"""Choosing VTK's render window before pyvista is imported: EGL when there is no display."""

from __future__ import annotations

import os
from typing import Any


def has_display() -> bool:
    """Whether an X or Wayland display is available for an interactive window."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def pyvista(off_screen: bool) -> Any:
    """The pyvista module, with VTK told to render through EGL when off screen and display-less.

    Without this VTK first tries X, prints a warning and only then falls back.
    """
    if off_screen and not has_display():
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    return pv
