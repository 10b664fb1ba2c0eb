"""Probes of a real clip: frames and reference points moved alike, an object pasted over the mouth."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.evaluation.probes import (
    move_frame,
    move_points,
    occluder_centres,
    occluder_texture,
    paste_ellipse,
    ramp,
    roll_zoom,
    similarity_about,
)


def test_the_ramp_rises_to_one_in_the_middle_and_returns():
    assert ramp(0, 11) == 0 and ramp(5, 11) == pytest.approx(1)
    assert ramp(10, 11) == pytest.approx(0, abs=1e-12)


def test_a_similarity_keeps_its_centre_and_turns_and_scales_about_it():
    centre = np.array([40.0, 30.0])
    a = similarity_about(centre, 90.0, 2.0)
    assert move_points(centre, a) == pytest.approx(centre)
    moved = move_points(centre + [10.0, 0.0], a)
    assert np.linalg.norm(moved - centre) == pytest.approx(20.0)
    assert moved == pytest.approx(centre + [0.0, -20.0])  # counter-clockwise on screen (y down)


def test_a_moved_frame_and_its_moved_points_still_agree():
    """A bright dot in the frame lands where its point is moved to."""
    image = np.zeros((120, 160), np.float32)
    image[50, 70] = 255.0
    affine = roll_zoom(9, np.array([80.0, 60.0]), 30.0, 0.3)[4]  # the middle frame: 30°, 1.3x
    moved = move_frame(image, affine)
    y, x = np.unravel_index(np.argmax(moved), moved.shape)
    assert np.hypot(*(move_points(np.array([70.0, 50.0]), affine) - [x, y])) <= 1.0


def test_the_object_comes_in_stays_on_the_mouth_and_leaves():
    mouth = np.tile([100.0, 80.0], (60, 1))
    centres = occluder_centres(mouth, 40.0, 10, 25, 55)
    assert np.isnan(centres[:10]).all() and np.isnan(centres[56:]).all()
    assert centres[25:41] == pytest.approx(mouth[25:41])
    assert np.linalg.norm(centres[10] - mouth[10]) > 40 and np.linalg.norm(centres[55] - mouth[55]) > 40


def test_an_ellipse_replaces_the_pixels_inside_and_leaves_the_rest():
    image = np.full((60, 80, 3), 200, np.uint8)
    texture = occluder_texture((60, 80), None)
    out = paste_ellipse(image, np.array([40.0, 30.0]), (10.0, 6.0), texture)
    assert (out[30, 40] == texture[30, 40]).all() and (out[5, 5] == 200).all()
    assert (paste_ellipse(image, np.array([np.nan, np.nan]), (10.0, 6.0), texture) == image).all()
    skin = occluder_texture((60, 80), np.array([120.0, 150.0, 200.0]))
    assert np.abs(skin.reshape(-1, 3).mean(axis=0) - [120, 150, 200]).max() < 0.2 * 200
