"""The README's Python API example runs as written (with a real clip for its video)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _example() -> str:
    text = README.read_text()
    marker = text.index("<!-- python-api-example")
    match = re.search(r"```python\n(.*?)```", text[marker:], re.S)
    assert match, "the README lost its Python API example"
    return match.group(1)


def test_the_readme_python_api_example_runs_and_writes_nothing(shared_data, tmp_path, monkeypatch, capsys):
    code = _example()
    assert 'clip = "clip.mp4"' in code
    clip = shared_data / "video" / "single_face.mp4"
    monkeypatch.chdir(tmp_path)
    exec(compile(code.replace('clip = "clip.mp4"', f"clip = {str(clip)!r}"), "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("(30, ") and out[0].split(") (")[1].endswith(", 3) 1.0")
    assert out[1] == "(72, 44, 2) 72 valid frames"
    assert list(tmp_path.iterdir()) == []


def test_frames_from_an_array_capture_as_the_video_file_does(shared_data):
    import cv2
    import numpy as np
    from nodeflow_capture.types import frames

    import nodeflow

    clip = shared_data / "video" / "single_face.mp4"
    reader = cv2.VideoCapture(str(clip))
    video = np.stack([image for ok, image in iter(reader.read, (False, None)) if ok])
    fed = nodeflow.run("capture2d", sources={"src": frames(video, 30.0)}, outputs=["vertices"])
    read = nodeflow.run("capture2d", inputs={"video": str(clip)}, outputs=["vertices"])
    np.testing.assert_array_equal(fed.array("vertices"), read.array("vertices"))
