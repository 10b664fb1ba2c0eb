"""ParticleFilter: CONDENSATION per feature point to stabilise LK (SPEC §2.1; Isard & Blake 1998).

State per point: position and velocity; dynamics: constant velocity plus
Gaussian noise; observation: the normalised cross-correlation of the point's
template with the frame at each particle (one ``cv2.matchTemplate`` map per
point over its search window, then every particle's likelihood is a bilinear
lookup in that map) times a Gaussian around the LK measurement whose width
grows as LK's confidence falls; estimate: the weighted mean; systematic
resampling when the effective sample size drops below a share of the
particles. Vectorised over points and particles (no loop per particle).

The filter state (particles, weights, templates) is an output fed back
through a back edge, so it is visible, and reset by giving no previous state:

YAML::

    pf:
      type: ParticleFilter
      inputs: {frame: src.frame, measurement: lk.points, confidence: lk.confidence,
               state: pf.state@prev, init: init.points}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.particles import ParticleState, PFParams, filter_step, start_state
from nodeflow_capture.types import CONFIDENCE, FRAME, POINTS, Frame

from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value


class ParticleFilter(Node):
    """CONDENSATION per feature point: LK measurement × template NCC, weighted-mean estimate."""

    Params = PFParams

    frame = Input(FRAME, description="this frame")
    measurement = Input(POINTS, description="LK points this frame, px")
    confidence = Input(CONFIDENCE, optional=True, description="LK confidence, 0..1")
    state = Input(Value(ParticleState), optional=True, description="previous state (back edge)")
    init = Input(POINTS, optional=True, description="restart the filter at these points")
    points = Output(POINTS, description="filtered points, px")
    point_confidence = Output(CONFIDENCE, description="appearance match at the estimate, 0..1")
    state_out = Output(Value(ParticleState), description="the state to feed back")

    def open(self) -> None:
        self._rng = np.random.default_rng(self.params.seed)

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.params.seed)

    def _start(self, frame: Frame, points: np.ndarray) -> dict[str, Any]:
        state = start_state(frame.gray, points, self.params, self._rng)
        return {"points": np.asarray(points, np.float32),
                "point_confidence": np.ones(len(points), np.float32), "state_out": state}

    def process(self, timestamp: int, frame: Frame, measurement: np.ndarray,
                confidence: np.ndarray | None = None, state: ParticleState | None = None,
                init: np.ndarray | None = None) -> dict[str, Any]:
        if init is not None or state is None or len(state.particles) != len(measurement):
            return self._start(frame, measurement if init is None else init)
        estimate, match, new_state = filter_step(state, frame.gray, measurement, confidence,
                                                 self.params, self._rng)
        return {"points": estimate.astype(np.float32),
                "point_confidence": np.clip(match, 0, 1).astype(np.float32),
                "state_out": new_state}
