"""The interactive window under a virtual X display (xvfb-run): playing advances frames, keys answer."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

SCRIPT = """
import sys, time
from nodeflow_capture.pyvista_backend import pyvista
from nodeflow_viewer.run_data import load_run
from nodeflow_viewer.scene import Scene
from nodeflow_viewer.app import Player
scene = Scene(pyvista(False), load_run(sys.argv[1]), False, scalars="error", panel_size=(240, 200))
player = Player(scene, fps=30)
scene.plotter.show(interactive_update=True, auto_close=False)
player.playing = True
start = time.perf_counter()
while time.perf_counter() - start < 2.0 and scene.frame < 5:
    scene.plotter.update(stime=5)
interactor = scene.plotter.iren.interactor
interactor.SetKeySym("m")
interactor.InvokeEvent("KeyPressEvent")
print("frame", scene.frame, "hidden", sorted(scene.hidden))
scene.close()
"""


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run is not installed (Debian: xvfb)")
def test_the_window_plays_and_answers_keys(demo_run):
    """Also when an earlier offscreen render in the process chose EGL (the window must drop it)."""
    env = {**os.environ, "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}
    done = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x720x24", sys.executable, "-c", SCRIPT,
                           str(demo_run)], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    line = [ln for ln in done.stdout.splitlines() if ln.startswith("frame")][-1]
    frame = int(line.split()[1])
    assert frame >= 2 and "edges" in line
