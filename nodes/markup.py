"""Named landmark subsets ("markups"): which points the capture tracks, as data.

A markup file (``nodes/markups/<name>.yaml``) maps point groups to indices of
a source markup (iBUG 68), names the outline of the face region and optional
holes. Nothing about the 44 capture points is hard-coded in the nodes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import yaml
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.landmarks import read_landmarks

MARKUP_DIR = Path(__file__).parent / "markups"


@dataclass(frozen=True)
class Markup:
    """A subset of a landmark markup.

    Attributes
    ----------
    name : str
    groups : dict of str to tuple
        Group name → entries; an entry is a source index or a tuple of source
        indices whose mean is the point.
    outline : tuple of int
        Indices (into this markup's points) of the face outline polygon.
    holes : dict of str to tuple of int
        Optional hole polygons, same indexing.
    stable : tuple of int
        Points that follow the head rather than the expression (same
        indexing; all points when the file names none).
    """

    name: str
    groups: dict
    outline: tuple
    holes: dict
    stable: tuple = ()

    @property
    def entries(self) -> list:
        return [e for group in self.groups.values() for e in group]

    @property
    def size(self) -> int:
        return len(self.entries)

    def group_of_points(self) -> list[str]:
        """Group name of each point, in order."""
        return [name for name, group in self.groups.items() for _ in group]

    def read_points(self, path: str) -> np.ndarray:
        """(size, 2) float32 markup points from a landmarks file of 68 iBUG points or of these points."""
        raw = read_landmarks(path)
        if len(raw) == 68:
            return self.select(raw)
        if len(raw) == self.size:
            return raw.astype(np.float32)
        raise InputError(f"{path}: {len(raw)} points; expected 68 iBUG landmarks or the {self.size} "
                        f"points of markup '{self.name}'")

    def select(self, landmarks: np.ndarray, dtype: type = np.float32) -> np.ndarray:
        """(68, d) source landmarks → (size, d) markup points (float32 unless ``dtype``)."""
        landmarks = np.asarray(landmarks, np.float64)
        out = [landmarks[list(e)].mean(axis=0) if isinstance(e, tuple) else landmarks[e]
               for e in self.entries]
        return np.asarray(out, dtype)


@cache
def load_markup(name: str) -> Markup:
    """Load ``nodes/markups/<name>.yaml`` (or a path to such a file)."""
    path = Path(name) if name.endswith((".yaml", ".yml")) else MARKUP_DIR / f"{name}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in MARKUP_DIR.glob("*.yaml"))
        raise InputError(f"unknown markup '{name}' (known: {', '.join(known)})")
    doc = yaml.safe_load(path.read_text())
    groups = {g: tuple(tuple(e) if isinstance(e, list) else int(e) for e in entries)
              for g, entries in doc["groups"].items()}
    holes = {h: tuple(int(i) for i in idx) for h, idx in (doc.get("holes") or {}).items()}
    size = sum(len(g) for g in groups.values())
    stable = tuple(int(i) for i in doc.get("stable") or range(size))
    if any(not 0 <= i < size for i in stable):
        raise InputError(f"markup {path}: 'stable' names points outside 0..{size - 1}")
    return Markup(doc["name"], groups, tuple(int(i) for i in doc["outline"]), holes, stable)
