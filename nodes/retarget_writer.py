"""RetargetWriter: the retargeted motion as data — ``retarget.npz`` and a per-frame displacements CSV.

``retarget.npz``: ``rest (V, d)`` driving points on the target, ``triangles
(F, 3)``, ``feature_index (H,)``, ``scale`` (eqs. 12–13), per frame
``points (T, V, d)`` (target's head frame; NaN where there was no face),
``head (T, d+1, d+1)``, ``valid (T,)``, ``frame_index (T,)``, ``time_s (T,)``.
``displacements.csv``: one row per frame — ``frame, time_s, valid``, the
head's in-plane angle (degrees), scale and translation, then the
displacement of every feature point from rest (``dx0, dy0[, dz0], ...``,
target units).

YAML::

    record:
      type: RetargetWriter
      inputs: {frame: src.frame, rig: retarget.rig@latest, points: retarget.points, head: retarget.head}
"""

from __future__ import annotations

import csv
from typing import Any

import numpy as np
from nodeflow_capture.io.run_folder import RETARGET_NPZ
from nodeflow_capture.io.spill import FrameLog, OptionalRows, SpillArray, spill_folder, write_npz
from nodeflow_capture.retarget.port_types import DRIVING, HEAD, RIG
from nodeflow_capture.retarget.rig import Rig
from nodeflow_capture.types import FRAME, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input


def head_columns(head: np.ndarray) -> list[float]:
    """In-plane angle (deg), scale and translation (2 or 3 values) of a similarity matrix."""
    d = head.shape[0] - 1
    scale = float(abs(np.linalg.det(head[:d, :d])) ** (1.0 / d))
    angle = float(np.degrees(np.arctan2(head[1, 0], head[0, 0])))
    return [angle, scale, *head[:d, d].tolist()]


class RetargetWriter(Node):
    """Write retarget.npz and displacements.csv of the retargeted driving points."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        npz: str = Field(RETARGET_NPZ, description="arrays file in the run folder")
        csv: str | None = Field("displacements.csv", description="per-frame CSV (null: none)")

    frame = Input(FRAME, description="every frame (frames without points are invalid)")
    rig = Input(RIG, optional=True, description="the rig (hold it with @latest)")
    points = Input(DRIVING, optional=True, description="driving points this frame")
    head = Input(HEAD, optional=True, description="head similarity this frame")

    def open(self) -> None:
        folder = spill_folder(self.run.out_dir)
        self._points = OptionalRows(folder)
        self._heads = SpillArray(folder, np.float64)
        self._log = FrameLog()
        self._rig: Rig | None = None
        self._csv_file = self._csv = None

    def _start(self, rig: Rig) -> None:
        self._rig = rig
        for _ in range(len(self._log)):
            self._heads.append(np.eye(rig.dims + 1))
        if self.params.csv:
            self._csv_file = self.run.output_path(self.params.csv).open("w", newline="")
            self._csv = csv.writer(self._csv_file)
            axes = "xyz"[: rig.dims]
            head = ["head_angle_deg", "head_scale", *(f"head_t{a}" for a in axes)]
            cells = [f"d{a}{i}" for i in range(len(rig.feature_index)) for a in axes]
            self._csv.writerow(["frame", "time_s", "valid", *head, *cells])

    def process(self, timestamp: int, frame: Frame, rig: Rig | None = None, points: np.ndarray | None = None,
                head: np.ndarray | None = None) -> None:
        if rig is not None and self._rig is None:
            self._start(rig)
        valid = points is not None and self._rig is not None
        self._log.append(frame, valid)
        self._points.append(points if valid else None)
        if self._rig is None:
            return
        dims = self._rig.dims
        head = head if head is not None else np.eye(dims + 1)
        self._heads.append(head if valid else np.eye(dims + 1))
        if self._csv is not None:
            cells: list[str] = []
            if valid:
                moved = points[self._rig.feature_index] - self._rig.rest[self._rig.feature_index]
                cells = [f"{v:.5f}" for v in (*head_columns(head), *moved.ravel())]
            self._csv.writerow([frame.index, f"{frame.time_s:.6f}", int(valid), *cells])

    def close(self) -> None:
        try:
            if self._csv_file is not None:
                self._csv_file.close()
            if self._rig is not None and self._points.spill is not None:
                rig = self._rig
                arrays: dict[str, Any] = {
                    "rest": rig.rest, "triangles": rig.triangles, "feature_index": rig.feature_index,
                    "scale": np.float64(rig.scale), **self._log.arrays()}
                write_npz(self.run.output_path(self.params.npz), arrays,
                          {"points": (self._points.spill, None), "head": (self._heads, None)})
        finally:
            self._points.close()
            self._heads.close()
