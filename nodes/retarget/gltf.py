"""glTF 2.0 (binary ``.glb``) export of an animated mesh as morph targets, and reading it back.

One mesh with the rest positions, triangles and optional vertex colours; one
morph target per frame (its POSITION is that frame's offset from the rest);
one animation whose weights switch to frame k's target at time k / fps (STEP
interpolation). Blender imports it as shape keys driven by the animation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib as gl
from nodeflow_capture.errors import InputError


class _Buffer:
    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list[gl.BufferView] = []
        self.accessors: list[gl.Accessor] = []

    def add(self, data: np.ndarray, kind: str, component: int, target: int | None = None,
            bounds: bool = False, normalized: bool = False) -> int:
        while len(self.blob) % 4:
            self.blob.append(0)
        raw = np.ascontiguousarray(data).tobytes()
        self.views.append(gl.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=len(raw),
                                        target=target))
        self.blob.extend(raw)
        flat = data.reshape(len(data), -1)
        accessor = gl.Accessor(bufferView=len(self.views) - 1, componentType=component, count=len(data),
                               type=kind, normalized=normalized or None)
        if bounds:
            accessor.min = flat.min(axis=0).astype(float).tolist()
            accessor.max = flat.max(axis=0).astype(float).tolist()
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def write_morph_animation(path: Path, rest: np.ndarray, triangles: np.ndarray, frames: np.ndarray,
                          fps: float, colours: np.ndarray | None = None) -> None:
    """Write ``path`` (.glb): rest (N, 3), triangles (F, 3), frames (T, N, 3), colours (N, 3) uint8."""
    rest = np.asarray(rest, np.float32)
    frames = np.asarray(frames, np.float32)
    if frames.ndim != 3 or frames.shape[1:] != rest.shape:
        raise InputError(f"glTF export: frames must be (T, {len(rest)}, 3), got {frames.shape}")
    buf = _Buffer()
    position = buf.add(rest, gl.VEC3, gl.FLOAT, gl.ARRAY_BUFFER, bounds=True)
    indices = buf.add(np.asarray(triangles, np.uint32).reshape(-1), gl.SCALAR, gl.UNSIGNED_INT,
                      gl.ELEMENT_ARRAY_BUFFER)
    attributes = gl.Attributes(POSITION=position)
    if colours is not None:
        rgba = np.column_stack([np.asarray(colours, np.uint8)[:, :3], np.full(len(colours), 255, np.uint8)])
        attributes.COLOR_0 = buf.add(rgba, gl.VEC4, gl.UNSIGNED_BYTE, gl.ARRAY_BUFFER, normalized=True)
    targets = [gl.Attributes(POSITION=buf.add(frame - rest, gl.VEC3, gl.FLOAT, gl.ARRAY_BUFFER, bounds=True))
               for frame in frames]
    count = len(frames)
    times = buf.add(np.arange(count, dtype=np.float32) / np.float32(fps), gl.SCALAR, gl.FLOAT, bounds=True)
    weights = buf.add(np.eye(count, dtype=np.float32).reshape(-1), gl.SCALAR, gl.FLOAT)
    primitive = gl.Primitive(attributes=attributes, indices=indices, targets=targets,
                             material=0 if colours is not None else None)
    doc = gl.GLTF2(
        asset=gl.Asset(generator="nodeflow Deform3D", version="2.0"),
        scene=0, scenes=[gl.Scene(nodes=[0])], nodes=[gl.Node(mesh=0, name="target")],
        meshes=[gl.Mesh(primitives=[primitive], weights=[0.0] * count,
                        extras={"targetNames": [f"frame_{k:05d}" for k in range(count)]})],
        materials=[gl.Material(pbrMetallicRoughness=gl.PbrMetallicRoughness(metallicFactor=0.0,
                                                                            roughnessFactor=0.8))]
        if colours is not None else [],
        animations=[gl.Animation(name="capture", samplers=[gl.AnimationSampler(
            input=times, output=weights, interpolation=gl.ANIM_STEP)],
            channels=[gl.AnimationChannel(sampler=0,
                                          target=gl.AnimationChannelTarget(node=0, path="weights"))])],
        accessors=buf.accessors, bufferViews=buf.views, buffers=[gl.Buffer(byteLength=len(buf.blob))],
    )
    doc.set_binary_blob(bytes(buf.blob))
    doc.save_binary(str(path))


def read_morph_animation(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rest (N, 3), triangles (F, 3), frames (T, N, 3)) float32 / int64 from a .glb written above."""
    try:
        doc = gl.GLTF2().load_binary(str(path))
    except Exception as exc:
        raise InputError(f"{path}: not a readable glTF binary ({exc})") from exc
    blob = doc.binary_blob()
    kinds = {gl.SCALAR: 1, gl.VEC2: 2, gl.VEC3: 3, gl.VEC4: 4}
    dtypes = {gl.FLOAT: np.float32, gl.UNSIGNED_INT: np.uint32, gl.UNSIGNED_BYTE: np.uint8,
              gl.UNSIGNED_SHORT: np.uint16}

    def read(index: int) -> np.ndarray:
        accessor = doc.accessors[index]
        view = doc.bufferViews[accessor.bufferView]
        start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
        width = kinds[accessor.type]
        data = np.frombuffer(blob, dtypes[accessor.componentType], accessor.count * width, start)
        return data.reshape(accessor.count, width) if width > 1 else data

    primitive = doc.meshes[0].primitives[0]
    rest = read(primitive.attributes.POSITION)
    triangles = read(primitive.indices).reshape(-1, 3).astype(np.int64)
    offsets = [read(t["POSITION"] if isinstance(t, dict) else t.POSITION) for t in primitive.targets or []]
    frames = np.stack([rest + o for o in offsets]) if offsets else np.zeros((0, *rest.shape), np.float32)
    return rest.copy(), triangles, frames
