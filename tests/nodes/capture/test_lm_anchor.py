"""The landmark anchor term of the mesh tracker: free within its slack, Cauchy beyond, exact gradient;
its weight falls where the image tracks better than the landmark fit, and the smoothness's with it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nodeflow_capture.capture.lm import (
    LMParams,
    anchor_share,
    anchor_term,
    parallax_free,
    smoothness_share,
    tracking_error,
)
from nodeflow_capture.capture.mesh_model import MeshModel
from nodeflow_capture.lm_mesh_tracker import LMMeshTracker
from nodeflow_capture.types import Frame

from tests.nodes.capture.test_folds import MESH


def test_no_cost_within_the_slack_and_a_pull_beyond():
    model = MeshModel(MESH)
    x = MESH.vertices.astype(np.float64)
    anchor = x[MESH.feature_index] + [1.0, 0.0]
    cost, grad, diag = anchor_term(model, x, anchor, slack=2.0, width=5.0)
    assert cost == 0 and not grad.any() and not diag.any()
    cost, grad, diag = anchor_term(model, x, anchor + [3.0, 0.0], slack=2.0, width=5.0)
    assert cost > 0 and (grad[2 * MESH.feature_index] < 0).all()  # descent moves x towards +x
    free = np.setdiff1d(np.arange(MESH.n_vertices), MESH.feature_index)
    assert not grad[2 * free].any() and (diag[2 * MESH.feature_index] > 0).all()


def test_gradient_matches_finite_differences():
    model = MeshModel(MESH)
    rng = np.random.default_rng(3)
    x = MESH.vertices.astype(np.float64) + rng.normal(0, 2, (MESH.n_vertices, 2))
    anchor = MESH.vertices[MESH.feature_index] + rng.normal(0, 6, (len(MESH.feature_index), 2))
    _, grad, _ = anchor_term(model, x, anchor, slack=2.0, width=5.0)
    h = 1e-6
    for k in 2 * MESH.feature_index[:6]:
        xp, xm = x.ravel().copy(), x.ravel().copy()
        xp[k] += h
        xm[k] -= h
        numeric = (anchor_term(model, xp.reshape(-1, 2), anchor, 2.0, 5.0)[0]
                   - anchor_term(model, xm.reshape(-1, 2), anchor, 2.0, 5.0)[0]) / (2 * h)
        assert abs(numeric - 2 * grad[k]) < 1e-5 * max(1.0, abs(numeric))


def test_anchor_share_follows_the_tracking_error_against_the_fits():
    params = LMParams()  # anchor_sigma 0.05, anchor_full_at 0.45
    # 176x144-like: noise 10 over curvature 100 is 1 px against 0.05 * 20 = 1 px: error 1, full weight
    assert tracking_error(10.0, 100.0, 20.0, params) == pytest.approx(1.0)
    assert anchor_share(1.0, params) == 1.0
    # a crisp 640x480 render: 3 / sqrt(200) = 0.21 px against 0.05 * 67 = 3.35 px
    crisp = tracking_error(3.0, 200.0, 67.0, params)
    assert crisp == pytest.approx(3 / np.sqrt(200) / (0.05 * 67))
    assert anchor_share(crisp, params) == pytest.approx(crisp / 0.45)
    assert anchor_share(crisp, LMParams(anchor_full_at=0)) == 1.0


def test_the_smoothness_weighs_in_proportion_to_the_tracking_error_within_its_range():
    params = LMParams()  # lam_at 0.25, lam_range 0.25-5
    assert smoothness_share(0.25, params) == pytest.approx(1.0)
    assert smoothness_share(0.5, params) == pytest.approx(2.0)
    assert smoothness_share(0.01, params) == pytest.approx(0.25)
    assert smoothness_share(10.0, params) == pytest.approx(5.0)
    assert smoothness_share(0.01, LMParams(lam_at=0)) == 1.0
    with pytest.raises(ValueError, match="lam_range"):
        LMParams(lam_range=(2.0, 1.0))


def test_a_frame_leaves_less_parallax_free_the_less_sure_its_image_is():
    params = LMParams()  # lam_at 0.25
    assert parallax_free(0.01, params) == parallax_free(0.25, params) == 1.0
    assert parallax_free(0.5, params) == pytest.approx(0.25)  # the smoothness at twice its weight
    assert parallax_free(10.0, params) == pytest.approx(1 / 25)  # at the top of lam_range
    assert parallax_free(10.0, LMParams(lam_at=0)) == 1.0  # a fixed weight: the whole share


def _bump_error(scene, params: LMParams) -> float:
    """RMS error (px) of the vertices near a local 2.5 px bump of the face the guess does not have."""
    frame, mesh = scene
    h, w = frame.shape
    centre = mesh.vertices.mean(axis=0) + [25.0, 10.0]

    def bump(xy: np.ndarray) -> np.ndarray:
        return 2.5 * np.exp(-((xy - centre) ** 2).sum(axis=-1) / (2 * 18.0**2))[..., None] * [1.0, 0.6]

    gy, gx = np.mgrid[0:h, 0:w].astype(np.float64)
    grid = np.stack([gx, gy], axis=-1)
    source = (grid - bump(grid)).astype(np.float32)  # frame 1 shows frame 0 at x - d(x)
    frame1 = Frame(1, 1 / 30, cv2.remap(frame.bgr, source[..., 0], source[..., 1], cv2.INTER_CUBIC))
    truth = mesh.vertices.astype(np.float64)
    for _ in range(30):  # y - d(y) = v
        truth = mesh.vertices + bump(truth)
    lm = LMMeshTracker("lm", params)
    lm.open()
    v0 = lm.process(0, frame=frame, mesh=mesh)["vertices"]
    out = lm.process(1, frame=frame1, mesh=mesh, guess=v0, prev_frame=frame, prev_vertices=v0)
    near = np.linalg.norm(mesh.vertices - centre, axis=1) < 30
    return float(np.sqrt(((out["vertices"] - truth)[near] ** 2).sum(axis=1).mean()))


def test_on_a_crisp_image_the_mesh_follows_a_local_deformation_a_fixed_smoothness_flattens(scene):
    # least squares: a 2.5 px bump on a crisp image would otherwise be taken for an occluder
    adaptive = _bump_error(scene, LMParams(iterations=5, occlusion=0))
    fixed = _bump_error(scene, LMParams(iterations=5, occlusion=0, lam_at=0))
    assert adaptive < 0.8 * fixed  # measured 0.10 against 0.16 px (the share is 0.25 here)


def _biased_anchor_pull(scene, params: LMParams, blur: float = 0.0, noise: float = 0.0) -> float:
    """Mean x offset (px) of the tracked feature vertices from the truth, every anchor point 8 px to +x."""
    frame, mesh = scene
    a = np.float32([[1.0, 0.0, 1.5], [0.0, 1.0, -1.0]])
    img = cv2.warpAffine(frame.bgr, a, frame.bgr.shape[1::-1], flags=cv2.INTER_CUBIC,
                         borderMode=cv2.BORDER_REFLECT).astype(np.float64)
    if blur:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img += np.random.default_rng(1).normal(0, noise, img.shape)
    frame1 = Frame(1, 1 / 30, np.clip(img, 0, 255).astype(np.uint8))
    truth = mesh.vertices @ a[:, :2].T + a[:, 2]
    lm = LMMeshTracker("lm", params)
    lm.open()
    v0 = lm.process(0, frame=frame, mesh=mesh)["vertices"]
    out = lm.process(1, frame=frame1, mesh=mesh, guess=truth, prev_frame=frame, prev_vertices=v0,
                     anchor=truth[mesh.feature_index] + [8.0, 0.0])
    return float((out["vertices"] - truth)[mesh.feature_index, 0].mean())


def test_a_biased_anchor_pulls_less_where_the_image_tracks_well(scene):
    full, share = LMParams(anchor_full_at=0, iterations=5), LMParams(iterations=5)
    crisp = _biased_anchor_pull(scene, share) / _biased_anchor_pull(scene, full)
    # blurred (sigma 6 px) and noisy (5 gray levels) against the crisp reference: the image says less
    poor = _biased_anchor_pull(scene, share, 6.0, 5.0) / _biased_anchor_pull(scene, full, 6.0, 5.0)
    assert crisp < 0.6  # measured 0.50 (share 0.19)
    assert poor > crisp + 0.2  # 0.81 (share 0.56)
    always = LMParams(anchor_full_at=1e-6, iterations=5)  # the share is 1 on any image
    assert _biased_anchor_pull(scene, always) == _biased_anchor_pull(scene, full)


def _parallax_errors(scene, monkeypatch, change, params: LMParams) -> tuple[float, float]:
    """The smoothness's and the parallax's :func:`tracking_error` on a frame ``change(frame image)``."""
    import nodeflow_capture.capture.lm as lm_module

    frame, mesh = scene
    errors: dict[str, float] = {}

    def recording(name: str):
        real = getattr(lm_module, name)

        def record(error: float, params: LMParams) -> float:
            errors.setdefault(name, error)  # the frame's first call: the error at the start
            return real(error, params)
        return record

    for name in ("smoothness_share", "parallax_free"):
        monkeypatch.setattr(lm_module, name, recording(name))
    lm = LMMeshTracker("lm", params)
    lm.open()
    v0 = lm.process(0, frame=frame, mesh=mesh)["vertices"]
    lm._model.set_parallax(np.linalg.norm(mesh.vertices - mesh.vertices.mean(axis=0), axis=1), 0.9)
    frame1 = Frame(1, 1 / 30, change(frame.bgr.copy()))
    lm.process(1, frame=frame1, mesh=mesh, guess=v0, prev_frame=frame, prev_vertices=v0)
    return errors["smoothness_share"], errors["parallax_free"]


def test_a_hand_over_the_face_keeps_the_parallax_free_a_blurred_image_does_not(scene, monkeypatch):
    mesh = scene[1]
    x0, y0 = np.floor(mesh.vertices.min(axis=0)).astype(int)
    x1, y1 = np.ceil(mesh.vertices.max(axis=0)).astype(int)

    def cover(img: np.ndarray) -> np.ndarray:  # a flat "hand" over the lower third of the face
        img[y0 + 2 * (y1 - y0) // 3:y1, x0:x1] = 200
        return img

    def blur(img: np.ndarray) -> np.ndarray:
        noisy = cv2.GaussianBlur(img, (0, 0), 8.0) + np.random.default_rng(2).normal(0, 12, img.shape)
        return np.clip(noisy, 0, 255).astype(np.uint8)

    params = LMParams(lam_at=0.05)  # this crisp render's errors are a fifth of a real clip's
    smooth, free = _parallax_errors(scene, monkeypatch, cover, params)
    assert smoothness_share(smooth, params) > 2, "the hand is a reason for more smoothness"  # 0.18
    assert parallax_free(free, params) == 1.0, "but not for holding the parallax"  # 0.02
    _, free = _parallax_errors(scene, monkeypatch, blur, params)
    assert parallax_free(free, params) < 0.5, "a blurred, noisy image holds it"  # 0.15
