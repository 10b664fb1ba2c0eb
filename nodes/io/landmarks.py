"""Reading landmark files (iBUG ``.pts``, JSON, CSV) and writing ``.pts``."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from nodeflow_capture.errors import InputError


def read_pts(path: Path) -> np.ndarray:
    """iBUG ``.pts``: ``version``, ``n_points``, then ``{ x y ... }``; returns (N, 2) float64."""
    text = path.read_text()
    try:
        header, body = text.split("{", 1)
        body = body.split("}", 1)[0]
        values = np.array(body.split(), dtype=np.float64).reshape(-1, 2)
    except ValueError as exc:
        raise InputError(f"{path}: not a valid .pts file ({exc})") from exc
    for line in header.splitlines():
        if line.strip().startswith("n_points"):
            n = int(line.split(":")[1])
            if n != len(values):
                raise InputError(f"{path}: header says {n} points but the file has {len(values)}")
    return values


def write_pts(path: Path, points: np.ndarray) -> None:
    """Write (N, 2) points as an iBUG ``.pts`` file (version 1; NaN points written as ``nan``)."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    rows = "\n".join(f"{x:.3f} {y:.3f}" for x, y in points)
    Path(path).write_text(f"version: 1\nn_points: {len(points)}\n{{\n{rows}\n}}\n")


def read_json(path: Path) -> np.ndarray:
    """JSON: a list of ``[x, y]`` or ``{"points": [[x, y], ...]}``."""
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from exc
    if isinstance(doc, dict):
        doc = doc.get("points")
    try:
        values = np.asarray(doc, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{path}: 'points' must be a list of [x, y] pairs") from exc
    if values.ndim != 2 or values.shape[1] != 2:
        raise InputError(f"{path}: expected a list of [x, y] pairs, got shape {values.shape}")
    return values


def read_csv(path: Path) -> np.ndarray:
    """CSV: rows ``x,y`` (an optional header row is skipped)."""
    rows = []
    with path.open(newline="") as fh:
        for i, row in enumerate(csv.reader(fh)):
            if not row:
                continue
            try:
                rows.append([float(row[-2]), float(row[-1])])
            except (ValueError, IndexError):
                if i == 0:
                    continue
                raise InputError(f"{path}:{i + 1}: expected x,y numbers, got {row}") from None
    return np.asarray(rows, dtype=np.float64).reshape(-1, 2)


READERS = {".pts": read_pts, ".json": read_json, ".csv": read_csv}


def read_landmarks(path: str | Path) -> np.ndarray:
    """Read landmarks from ``.pts``, ``.json`` or ``.csv``; (N, 2) float64 px.

    Raises
    ------
    nodeflow_capture.errors.InputError
        For a missing file, an unknown extension, malformed content or NaNs.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"landmarks file not found: {path}")
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise InputError(f"{path}: unknown landmarks format (use {', '.join(READERS)})")
    values = reader(path)
    if not np.isfinite(values).all():
        raise InputError(f"{path}: landmarks contain NaN or infinite values")
    return values


def read_openface_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """An OpenFace-layout CSV (``frame, timestamp, confidence, success, x_0…x_67, y_0…y_67``).

    Returns ``success`` (T,) bool and the landmarks (T, 68, 2) float64 (NaN where missing).
    """
    try:
        table = np.genfromtxt(path, delimiter=",", names=True)
        xs = np.stack([table[f"x_{i}"] for i in range(68)], axis=-1)
        ys = np.stack([table[f"y_{i}"] for i in range(68)], axis=-1)
        success = np.atleast_1d(table["success"]) > 0
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not an OpenFace-layout landmarks CSV ({exc})") from exc
    return success, np.atleast_2d(np.stack([xs, ys], axis=-1).reshape(len(success), 68, 2))
