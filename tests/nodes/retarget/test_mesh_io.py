"""Mesh files: PLY/OBJ written here read back (pyvista), glTF morph targets reload with the same positions."""

from __future__ import annotations

import json

import numpy as np
import pytest
import pyvista as pv
from nodeflow_capture.errors import InputError
from nodeflow_capture.retarget.gltf import read_morph_animation, write_morph_animation
from nodeflow_capture.retarget.head3d import stylised_head
from nodeflow_capture.retarget.mesh_io import read_landmark_map, read_mesh, write_obj, write_ply


@pytest.fixture(scope="module")
def head():
    return stylised_head(1500)


def test_ply_and_obj_round_trip_through_pyvista(tmp_path, head):
    vertices, triangles, _, colours = head
    write_ply(tmp_path / "h.ply", vertices, triangles, colours)
    write_obj(tmp_path / "h.obj", vertices, triangles)
    for name, tol in (("h.ply", 1e-4), ("h.obj", 1e-4)):
        v, f, _ = read_mesh(tmp_path / name)
        np.testing.assert_allclose(v, vertices, atol=tol)
        np.testing.assert_array_equal(f, triangles)
    assert np.array_equal(read_mesh(tmp_path / "h.ply")[2], colours)


def test_gltf_export_reloads_with_the_same_vertex_positions(tmp_path, head):
    vertices, triangles, _, colours = head
    rng = np.random.default_rng(0)
    frames = (vertices[None] + rng.normal(0, 1.0, (6, *vertices.shape))).astype(np.float32)
    path = tmp_path / "anim.glb"
    write_morph_animation(path, vertices, triangles, frames, 30.0, colours)
    rest, tris, poses = read_morph_animation(path)
    np.testing.assert_allclose(rest, vertices, atol=1e-4)
    np.testing.assert_array_equal(tris, triangles)
    np.testing.assert_allclose(poses, frames, atol=1e-4)
    other = pv.read(str(path)).combine()
    assert other.n_points == len(vertices) and other.n_cells == len(triangles)
    np.testing.assert_allclose(np.sort(np.asarray(other.points), axis=0), np.sort(vertices, axis=0),
                               atol=1e-4)


def test_landmark_maps_in_every_format(tmp_path):
    ids = np.arange(100, 168)
    (tmp_path / "a.json").write_text(json.dumps(ids.tolist()))
    (tmp_path / "b.json").write_text(json.dumps({"ibug_vertex": ids.tolist()}))
    (tmp_path / "c.txt").write_text("\n".join(map(str, ids)))
    (tmp_path / "d.txt").write_text("[landmark_mappings]\n" + "\n".join(f"{i + 1} = {v}  # x" for i, v in
                                                                        enumerate(ids)))
    for name in ("a.json", "b.json", "c.txt", "d.txt"):
        np.testing.assert_array_equal(read_landmark_map(tmp_path / name, 500), ids)
    with pytest.raises(InputError, match="landmark 50 names vertex 150"):
        read_landmark_map(tmp_path / "a.json", 150)
    (tmp_path / "e.txt").write_text("1\n2\n")
    with pytest.raises(InputError, match="2 lines"):
        read_landmark_map(tmp_path / "e.txt", 500)


def test_an_unreadable_mesh_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_mesh(tmp_path / "none.obj")
    (tmp_path / "bad.ply").write_bytes(b"not a ply at all")
    with pytest.raises(InputError, match=r"bad\.ply"):
        read_mesh(tmp_path / "bad.ply")


def test_gltf_vertex_attributes_are_4_byte_aligned(tmp_path, head):
    """glTF 2.0 requires vertex attribute data aligned to 4 bytes (Khronos glTF-Validator checks it)."""
    import pygltflib as gl

    vertices, triangles, _, colours = head
    path = tmp_path / "anim.glb"
    write_morph_animation(path, vertices, triangles, vertices[None].astype(np.float32), 30.0, colours)
    doc = gl.GLTF2().load_binary(str(path))
    sizes = {gl.FLOAT: 4, gl.UNSIGNED_BYTE: 1, gl.UNSIGNED_INT: 4}
    widths = {gl.SCALAR: 1, gl.VEC3: 3, gl.VEC4: 4}
    primitive = doc.meshes[0].primitives[0]
    attributes = [primitive.attributes.POSITION, primitive.attributes.COLOR_0]
    attributes += [t["POSITION"] if isinstance(t, dict) else t.POSITION for t in primitive.targets]
    for index in attributes:
        accessor = doc.accessors[index]
        offset = (doc.bufferViews[accessor.bufferView].byteOffset or 0) + (accessor.byteOffset or 0)
        assert offset % 4 == 0
        assert (sizes[accessor.componentType] * widths[accessor.type]) % 4 == 0
