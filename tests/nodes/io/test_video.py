"""Videos that play in a browser: H.264 (or VP9) through PyAV, even sizes, checked after writing."""

from __future__ import annotations

import av
import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.video import VideoFile, check_video, even


def _frames(n: int, h: int, w: int):
    """Smooth moving colour gradients (what a video codec is made for)."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    return [np.stack([127 + 100 * np.sin((x + 2 * i) / 9), 127 + 100 * np.cos(y / 7),
                      np.full_like(x, 40.0 + 5 * i)], axis=-1).astype(np.uint8) for i in range(n)]


def _probe(path):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        decoded = [f.to_ndarray(format="bgr24") for f in container.decode(stream)]
        return stream.codec_context.name, stream.codec_context.pix_fmt, decoded


@pytest.mark.parametrize(("codec", "name", "expected"), [
    ("h264", "a.mp4", "h264"), ("vp9", "a.webm", "vp9"), ("mp4v", "a.mp4", "mpeg4")])
def test_each_codec_writes_a_file_that_decodes_with_every_frame(tmp_path, codec, name, expected):
    frames = _frames(12, 48, 64)
    video = VideoFile(tmp_path / name, 25.0, (64, 48), codec)
    for image in frames:
        video.write(image)
    video.close()
    found, pix_fmt, decoded = _probe(tmp_path / name)
    assert found == expected and len(decoded) == 12
    if codec != "mp4v":
        assert pix_fmt == "yuv420p"
    assert np.abs(decoded[5].astype(int) - frames[5].astype(int)).mean() < 6


def test_odd_sizes_are_padded_to_even_for_h264(tmp_path):
    frames = _frames(4, 47, 63)
    video = VideoFile(tmp_path / "odd.mp4", 30.0, (63, 47))
    for image in frames:
        video.write(image)
    video.close()
    _, _, decoded = _probe(tmp_path / "odd.mp4")
    assert decoded[0].shape == (48, 64, 3)
    assert even(frames[0]).shape == (48, 64, 3)
    np.testing.assert_array_equal(even(frames[0])[:, -1], even(frames[0])[:, -2])


def test_a_suffix_that_does_not_suit_the_codec_is_refused(tmp_path):
    with pytest.raises(InputError, match=r"codec vp9 is written as \.webm or \.mkv, not \.mp4"):
        VideoFile(tmp_path / "a.mp4", 25.0, (64, 48), "vp9")


def test_a_video_missing_frames_fails_its_check(tmp_path):
    video = VideoFile(tmp_path / "short.mp4", 25.0, (64, 48))
    for image in _frames(5, 48, 64):
        video.write(image)
    video.close()
    with pytest.raises(OSError, match=r"short\.mp4: the video holds 5 frames after 6 were written"):
        check_video(tmp_path / "short.mp4", 6, "short.mp4")
    (tmp_path / "broken.mp4").write_bytes((tmp_path / "short.mp4").read_bytes()[:300])
    with pytest.raises(OSError, match="cannot be read back"):
        check_video(tmp_path / "broken.mp4", 5, "broken.mp4")
