"""Stereo capture (SPEC §3): calibration, epipolar matching, triangulation, a synthetic stereo rig."""
