"""Port types of the retargeting nodes: targets, the rig, driving points, head motion."""

from __future__ import annotations

from nodeflow_capture.retarget.rig import Rig
from nodeflow_capture.retarget.targets import Target2D, Target3D

from nodeflow.ports import Array, Value

TARGET2D = Value(Target2D)
TARGET3D = Value(Target3D)
TARGET = Value((Target2D, Target3D))
RIG = Value(Rig)
DRIVING = Array(("V", "D"), "float64")
HEAD = Array(("K", "K"), "float64")
