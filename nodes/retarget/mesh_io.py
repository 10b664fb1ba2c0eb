"""3D target meshes and their landmark maps in; OBJ and PLY frames out.

Meshes are read with pyvista (OBJ, PLY, STL, VTK, glTF/GLB; polygons are
triangulated). A landmark map names the vertex of each iBUG landmark: JSON
(a list of 68 vertex indices, ``{"ibug_vertex": [...]}`` or
``{"<landmark>": vertex}``, 0-based landmarks, ``null`` for a missing one), a
text file with one vertex index per line (68 lines), or eos's TOML mapping
(``ibug_to_sfm.txt``: ``<landmark> = <vertex>`` lines, 1-based landmarks).
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
from nodeflow_capture.errors import InputError


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(vertices (N, 3) float64, triangles (F, 3) int64, colours (N, 3) uint8 RGB or None)."""
    import pyvista as pv

    path = Path(path)
    if not path.is_file():
        raise InputError(f"target mesh {path}: no such file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = pv.read(str(path))
    except Exception as exc:
        raise InputError(f"target mesh {path}: cannot read it ({exc})") from exc
    if isinstance(data, pv.MultiBlock):
        data = data.combine()
    surface = data.extract_surface(algorithm="dataset_surface").triangulate()
    if surface.n_points == 0 or surface.n_cells == 0:
        raise InputError(f"target mesh {path}: no triangles in the file")
    faces = np.asarray(surface.faces).reshape(-1, 4)
    if not (faces[:, 0] == 3).all():
        raise InputError(f"target mesh {path}: could not be reduced to triangles")
    vertices = np.asarray(surface.points, np.float64)
    if not np.isfinite(vertices).all():
        raise InputError(f"target mesh {path}: vertex positions contain NaN or infinity")
    colours = None
    for name in ("RGB", "RGBA", "rgb", "COLOR_0", "Colors"):
        if name in surface.point_data:
            values = np.asarray(surface.point_data[name])
            if values.ndim == 2 and values.shape[1] >= 3:
                if values.dtype != np.uint8:
                    values = np.clip(values * (255.0 if values.max() <= 1.0 else 1.0), 0, 255)
                colours = values[:, :3].astype(np.uint8)
                break
    return vertices, faces[:, 1:].astype(np.int64), colours


def read_landmark_map(path: str | Path, n_vertices: int) -> np.ndarray:
    """(68,) int64 vertex of each iBUG landmark, −1 where the map has none."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"landmark map {path}: no such file")
    text = path.read_text()
    out = np.full(68, -1, np.int64)
    if path.suffix.lower() == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"landmark map {path}: invalid JSON at line {exc.lineno}: {exc.msg}") from exc
        if isinstance(doc, dict) and "ibug_vertex" in doc:
            doc = doc["ibug_vertex"]
        pairs = enumerate(doc) if isinstance(doc, list) else doc.items()
        for key, value in pairs:
            _assign(out, key, value, 0, path)
    elif "=" in text:
        for number, vertex in re.findall(r"^\s*(\d+)\s*=\s*(\d+)", text, flags=re.MULTILINE):
            _assign(out, number, vertex, 1, path)
    else:
        values = [line.split("#")[0].strip() for line in text.splitlines()]
        values = [v for v in values if v]
        if len(values) != 68:
            raise InputError(f"landmark map {path}: {len(values)} lines; expected one vertex index per "
                            "iBUG landmark (68)")
        for i, value in enumerate(values):
            _assign(out, i, value, 0, path)
    bad = out >= n_vertices
    if bad.any():
        raise InputError(f"landmark map {path}: landmark {int(np.flatnonzero(bad)[0])} names vertex "
                        f"{int(out[bad][0])}, but the mesh has {n_vertices} vertices")
    return out


def _assign(out: np.ndarray, key: object, value: object, base: int, path: Path) -> None:
    if value is None:
        return
    try:
        index, vertex = int(key) - base, int(value)
    except (TypeError, ValueError):
        raise InputError(f"landmark map {path}: '{key}: {value}' is not landmark: vertex") from None
    if not 0 <= index < 68 or vertex < 0:
        raise InputError(f"landmark map {path}: landmark {key} → vertex {value} is out of range")
    out[index] = vertex


def write_obj(path: Path, vertices: np.ndarray, triangles: np.ndarray) -> None:
    """A Wavefront OBJ with vertices (N, 3) and 1-based triangle faces."""
    lines = ["v " + " ".join(f"{c:.5f}" for c in row) for row in np.asarray(vertices, np.float64)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(triangles)]
    path.write_text("\n".join(lines) + "\n")


def write_ply(path: Path, vertices: np.ndarray, triangles: np.ndarray, colours: np.ndarray | None) -> None:
    """A binary little-endian PLY with float vertices, optional uchar RGB, and triangle faces."""
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if colours is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    verts = np.zeros(len(vertices), fields)
    for axis, name in enumerate("xyz"):
        verts[name] = vertices[:, axis]
    if colours is not None:
        for axis, name in enumerate(("red", "green", "blue")):
            verts[name] = colours[:, axis]
    faces = np.zeros(len(triangles), [("n", "u1"), ("v", "<i4", (3,))])
    faces["n"], faces["v"] = 3, triangles
    props = "".join(f"property {'float' if t == '<f4' else 'uchar'} {n}\n" for n, t in fields)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\n{props}"
              f"element face {len(triangles)}\nproperty list uchar int vertex_indices\nend_header\n")
    with path.open("wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(verts.tobytes())
        fh.write(faces.tobytes())
