"""Offscreen renders of a small run: not blank, changing between frames, layers, colours, picking."""

from __future__ import annotations

import shutil
import time

import numpy as np
import pytest
from nodeflow_capture.pyvista_backend import pyvista
from nodeflow_viewer.app import Player
from nodeflow_viewer.run_data import load_run
from nodeflow_viewer.scene import Scene


@pytest.fixture()
def scene(demo_run):
    run = load_run(demo_run)
    scene = Scene(pyvista(True), run, True, scalars="error", panel_size=(320, 260))
    yield scene
    scene.close()
    run.close()


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(a.astype(np.int16) - b.astype(np.int16)) > 8))


def test_renders_are_not_blank_and_change_between_frames(scene):
    first = scene.image()
    assert first.shape[:2] == (260 + 260 // 3, 3 * 320)
    assert first.std() > 30 and len(np.unique(first.reshape(-1, 3), axis=0)) > 500
    scene.show(7)
    last = scene.image()
    assert _changed(first, last) > 0.005
    for panel in range(3):
        columns = slice(panel * 320, (panel + 1) * 320)
        assert last[:260, columns].std() > 10


def test_layers_toggle_and_colours_follow_the_quantity(scene):
    with_edges = scene.image()
    scene.toggle("edges")
    scene.toggle("points")
    assert _changed(with_edges, scene.image()) > 0.001
    scene.toggle("edges")
    scene.toggle("points")
    assert _changed(with_edges, scene.image()) < 0.001


def test_picking_moves_the_trajectory_chart_to_the_nearest_vertex(scene):
    xy = scene.run.capture["vertices"][0][17]
    assert scene.pick_nearest(np.array([xy[0] + 0.3, -xy[1], 1.0])) == 17
    before = scene.image()
    scene.pick(17)
    assert scene.chart.vertex == 17 and scene.panels[0].picked == 17
    assert _changed(before, scene.image()) > 0.0005


def test_the_player_steps_slides_and_plays(scene):
    player = Player(scene, fps=30)
    player.step(3)
    assert scene.frame == 3
    player._slide(6.4)
    assert scene.frame == 6
    player._play(True)
    player._last = 0.0
    player._tick(0)
    assert scene.frame == 7
    player._last = time.perf_counter()  # as if that frame had just been shown (drawing it may take > 1/fps)
    player._tick(0)
    assert scene.frame == 7, "a tick sooner than 1/fps after the last shows no new frame"


def test_a_stereo_run_shows_its_3d_capture_coloured_by_reprojection_error(demo_run, tmp_path):
    stereo = tmp_path / "stereo"
    shutil.copytree(demo_run, stereo)
    with np.load(demo_run / "capture.npz") as data:
        arrays = {k: data[k] for k in data.files}
    xy = arrays["vertices"]
    depth = 600.0 + 0.01 * ((xy[..., 0] - 320) ** 2 + (xy[..., 1] - 240) ** 2) ** 0.5
    arrays["vertices3d"] = np.concatenate(
        [(xy - [320, 240]) * depth[..., None] / 800, depth[..., None]], axis=2
    )
    arrays["reprojection_error"] = np.abs(np.random.default_rng(0).normal(0, 0.2, xy.shape[:2])).astype(
        np.float32
    )
    np.savez(stereo / "capture.npz", **arrays)
    run = load_run(stereo)
    scene = Scene(pyvista(True), run, True, scalars="reprojection", panel_size=(240, 200))
    try:
        assert len(scene.panels) == 4
        image = scene.image()
        assert image[:200, 240:480].std() > 10
    finally:
        scene.close()
        run.close()
