"""The interactive viewer: a frame slider, play/pause at a chosen frame rate, picking, layer keys.

Keys: space play/pause, Left/Right one frame, m mesh edges, n feature points,
t texture, c coloured surface, r reset the camera (of the panel under the
mouse), k screenshot (``view_<frame>.png`` in the run folder). Right-click a
vertex of the capture mesh to plot its trajectory.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from nodeflow_viewer.scene import Scene


class Player:
    """Drives a :class:`Scene` from widgets and a repeating timer."""

    def __init__(self, scene: Scene, fps: float):
        self.scene, self.fps, self.playing = scene, fps, False
        self._last = time.perf_counter()
        plotter = scene.plotter
        plotter.subplot(0, 0)
        last = scene.run.frames - 1
        self.slider = plotter.add_slider_widget(
            self._slide,
            [0, max(last, 1)],
            value=0,
            title="frame",
            pointa=(0.05, 0.06),
            pointb=(0.7, 0.06),
            fmt="%.0f",
            interaction_event="always",
            color="black",
        )
        plotter.add_slider_widget(
            self._rate,
            [1, 120],
            value=fps,
            title="fps",
            pointa=(0.75, 0.06),
            pointb=(0.97, 0.06),
            fmt="%.0f",
            color="black",
        )
        plotter.add_checkbox_button_widget(self._play, value=False, position=(10, 60), size=28)
        for key, action in (
            ("space", self._toggle_play),
            ("Left", lambda: self.step(-1)),
            ("Right", lambda: self.step(1)),
            ("m", lambda: self._layer("edges")),
            ("n", lambda: self._layer("points")),
            ("t", lambda: self._layer("texture")),
            ("c", lambda: self._layer("surface")),
            ("k", self._screenshot),
        ):
            plotter.add_key_event(key, action)
        plotter.enable_point_picking(
            callback=self._picked, show_message=False, left_clicking=False, show_point=False
        )
        plotter.add_timer_event(max_steps=10**9, duration=10, callback=self._tick)

    def step(self, delta: int) -> None:
        self.go(self.scene.frame + delta)

    def go(self, frame: int) -> None:
        self.scene.show(frame)
        self.slider.GetRepresentation().SetValue(self.scene.frame)
        self.scene.plotter.render()

    def _slide(self, value: float) -> None:
        if round(value) != self.scene.frame:
            self.scene.show(round(value))

    def _rate(self, value: float) -> None:
        self.fps = max(float(value), 1.0)

    def _play(self, state: bool) -> None:
        self.playing = bool(state)

    def _toggle_play(self) -> None:
        self.playing = not self.playing

    def _layer(self, name: str) -> None:
        self.scene.toggle(name)
        self.scene.plotter.render()

    def _screenshot(self) -> None:
        path = Path(self.scene.run.folder) / f"view_{self.scene.frame:05d}.png"
        self.scene.screenshot(str(path))
        print(f"wrote {path}")

    def _picked(self, point: Any) -> None:
        vertex = self.scene.pick_nearest(point)
        if vertex is not None and self.scene.chart is not None:
            self.scene.pick(vertex)
            self.scene.plotter.render()

    def _tick(self, _step: int) -> None:
        now = time.perf_counter()
        if not self.playing or now - self._last < 1.0 / self.fps:
            return
        self._last = now
        self.go((self.scene.frame + 1) % self.scene.run.frames)


def run_interactive(scene: Scene, fps: float) -> None:
    """Open the window and hand control to the user until it is closed."""
    Player(scene, fps)
    scene.plotter.show(title=f"nodeflow view {scene.run.folder}")
