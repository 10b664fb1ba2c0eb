"""CameraPair: real clips, image sequences, corrupt files, stereo pairing."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nodeflow_capture.camera_pair import CameraPair

from nodeflow.errors import UserError


def _packets(**params):
    node = CameraPair("src", CameraPair.Params(**params))
    node.open()
    return node, list(node.packets())


def test_real_clip_decodes_with_real_timestamps(shared_data):
    node, packets = _packets(path=str(shared_data / "video" / "single_face.mp4"))
    assert len(packets) == 72 == node.length()
    ts = [t for t, _ in packets]
    assert ts[0] == 0 and abs(ts[1] - 33333) <= 1 and all(np.diff(ts) > 0)
    frame = packets[5][1]["frame"]
    assert frame.shape == (360, 640) and frame.index == 5 and frame.gray.dtype == np.float32
    assert frame.gradients is frame.gradients


def test_image_sequence_and_missing_files(tmp_path):
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"f{i:02d}.png"), np.full((20, 30, 3), i * 40, np.uint8))
    _, packets = _packets(path=str(tmp_path / "*.png"), fps=10)
    assert [t for t, _ in packets] == [0, 100000, 200000]
    with pytest.raises(UserError, match="no image matches"):
        _packets(path=str(tmp_path / "*.jpg"))
    with pytest.raises(UserError, match="video file not found"):
        _packets(path=str(tmp_path / "missing.mp4"))
    (tmp_path / "f01.png").write_bytes(b"garbage")
    with pytest.raises(UserError, match=r"cannot read image .*f01\.png"):
        _packets(path=str(tmp_path / "*.png"))


def test_corrupt_video_is_a_clear_error(tmp_path):
    bad = tmp_path / "corrupt.mp4"
    bad.write_bytes(b"\x00\x00\x00\x18ftypmp42" + b"\x17" * 5000)
    with pytest.raises(UserError, match=r"corrupt\.mp4"):
        _packets(path=str(bad))


def test_stereo_pairs_and_length_mismatch(tmp_path):
    for side, n in (("l", 3), ("r", 2)):
        for i in range(n):
            cv2.imwrite(str(tmp_path / f"{side}{i}.png"), np.zeros((8, 8, 3), np.uint8))
    node = CameraPair("src", CameraPair.Params(path=str(tmp_path / "l*.png"), right=str(tmp_path / "r*.png")))
    node.open()
    packets = node.packets()
    first = next(packets)[1]
    assert set(first) == {"frame", "right"}
    with pytest.raises(UserError, match="different lengths"):
        list(packets)


def test_stereo_videos_at_different_frame_rates_cannot_be_paired(tmp_path):
    for name, fps in (("l.avi", 30.0), ("r.avi", 25.0)):
        writer = cv2.VideoWriter(str(tmp_path / name), cv2.VideoWriter_fourcc(*"MJPG"), fps, (32, 32))
        for _ in range(4):
            writer.write(np.zeros((32, 32, 3), np.uint8))
        writer.release()
    node = CameraPair("src", CameraPair.Params(path=str(tmp_path / "l.avi"), right=str(tmp_path / "r.avi")))
    node.open()
    with pytest.raises(UserError, match=r"30 frames/s but .*r\.avi at 25"):
        list(node.packets())


def test_an_image_sequence_of_mixed_sizes_is_refused_naming_the_first_odd_frame(tmp_path):
    for i in range(6):
        size = (180, 320) if i % 2 else (360, 640)
        cv2.imwrite(str(tmp_path / f"f{i:02d}.png"), np.full((*size, 3), 40, np.uint8))
    with pytest.raises(UserError, match=r"f01\.png is 320x180 but the sequence's first, .*f00\.png, "
                                        r"is 640x360"):
        _packets(path=str(tmp_path / "*.png"))


def test_a_truncated_video_is_reported_with_both_frame_counts(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (64, 48))
    rng = np.random.default_rng(0)
    for _ in range(72):
        writer.write(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
    writer.release()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    node, packets = _packets(path=str(path))
    assert 0 < len(packets) < 72
    assert node.run.report == [f"video {path}: decoding ended after {len(packets)} frames, its header "
                               "says 72 (truncated or damaged file, or an overstated header)"]


def test_a_file_whose_name_has_glob_characters_is_a_file(tmp_path):
    path = tmp_path / "take [1].avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (64, 48))
    for i in range(5):
        writer.write(np.full((48, 64, 3), i * 30, np.uint8))
    writer.release()
    node, packets = _packets(path=str(path))
    assert len(packets) == 5 == node.length()
