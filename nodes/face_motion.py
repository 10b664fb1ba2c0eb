"""Known, smooth, expression-like face motion for synthetic ground-truth clips.

A frame-0 point ``x`` is at

    F_t(x) = c + s(t) R(θ(t)) (x + D_t(x) − c) + τ(t)

in frame ``t``: ``D_t`` is a sum of Gaussian bumps anchored at facial
landmarks (mouth opening, smile, brow raise, blink squeeze), each scaled by a
smooth time profile in [0, 1]; ``s, θ, τ`` are a small similarity head motion
about the face centre ``c``. ``F_t`` is analytic, so the true position of any
frame-0 point in any frame is exact; rendering needs ``F_t⁻¹``, found by a
fixed-point iteration (``D`` is a contraction: its Jacobian norm stays below
about 0.4, checked by the tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Bump:
    """One Gaussian displacement bump: ``vector · exp(-|x - centre|² / 2σ²)``."""

    component: str
    centre: tuple[float, float]
    vector: tuple[float, float]
    sigma: float


def _mean(landmarks: np.ndarray, idx: list[int]) -> tuple[float, float]:
    m = landmarks[idx].mean(axis=0)
    return float(m[0]), float(m[1])


def expression_bumps(landmarks: np.ndarray, scale: float = 1.0) -> list[Bump]:
    """The bumps of the four expressions, sized by the face height.

    Parameters
    ----------
    landmarks : ndarray, (68, 2)
        iBUG landmarks in frame 0, px.
    scale : float
        Multiplier of every amplitude (0 = no expression).
    """
    lm = np.asarray(landmarks, np.float64)
    h = float(lm[8, 1] - lm[17:27, 1].mean())
    a = scale * h
    b = []
    b.append(Bump("mouth_open", _mean(lm, [56, 57, 58, 65, 66, 67]), (0.0, 0.050 * a), 0.10 * h))
    b.append(Bump("mouth_open", _mean(lm, [7, 8, 9]), (0.0, 0.040 * a), 0.16 * h))
    b.append(Bump("mouth_open", _mean(lm, [50, 51, 52, 61, 62, 63]), (0.0, -0.010 * a), 0.07 * h))
    b.append(Bump("smile", _mean(lm, [48]), (-0.022 * a, -0.018 * a), 0.08 * h))
    b.append(Bump("smile", _mean(lm, [54]), (0.022 * a, -0.018 * a), 0.08 * h))
    b.append(Bump("brow_raise", _mean(lm, [18, 19, 20]), (0.0, -0.032 * a), 0.11 * h))
    b.append(Bump("brow_raise", _mean(lm, [23, 24, 25]), (0.0, -0.032 * a), 0.11 * h))
    for upper, lower in (([37, 38], [40, 41]), ([43, 44], [46, 47])):
        b.append(Bump("blink", _mean(lm, upper), (0.0, 0.011 * a), 0.04 * h))
        b.append(Bump("blink", _mean(lm, lower), (0.0, -0.005 * a), 0.035 * h))
    return b


def _bump(t: np.ndarray | float, start: float, end: float) -> np.ndarray:
    """sin² bump: 0 before ``start`` and after ``end``, 1 in the middle, C¹-smooth."""
    u = np.clip((np.asarray(t, np.float64) - start) / (end - start), 0.0, 1.0)
    return np.sin(np.pi * u) ** 2


class FaceMotion:
    """The motion of a synthetic clip.

    Parameters
    ----------
    landmarks : ndarray, (68, 2)
        Frame-0 iBUG landmarks, px.
    n_frames : int
        Clip length; the time profiles are laid out over it.
    expression : float
        Expression amplitude multiplier.
    head : float
        Head-motion amplitude multiplier (rotation ±2.5°, scale ±2 %, shift ±6 px at 1).
    fast_mouth : bool
        Add a fast mouth open/close (8 frames) in the middle of the clip.
    """

    def __init__(self, landmarks: np.ndarray, n_frames: int, expression: float = 1.0,
                 head: float = 1.0, fast_mouth: bool = False):
        lm = np.asarray(landmarks, np.float64)
        self.n_frames = int(n_frames)
        self.head = float(head)
        self.fast_mouth = bool(fast_mouth)
        self.centre = lm.mean(axis=0)
        self.bumps = expression_bumps(lm, expression)
        self._centres = np.array([b.centre for b in self.bumps])
        self._vectors = np.array([b.vector for b in self.bumps])
        self._inv2s2 = np.array([0.5 / b.sigma**2 for b in self.bumps])
        self._components = [b.component for b in self.bumps]

    def profile(self, t: float) -> dict[str, float]:
        """Activation in [0, 1] of each expression at frame ``t``."""
        n = max(self.n_frames - 1, 1)
        mouth = _bump(t, 0.08 * n, 0.42 * n) + _bump(t, 0.62 * n, 0.92 * n)
        if self.fast_mouth:
            mid = 0.5 * n
            mouth = mouth + _bump(t, mid - 4, mid + 4)
        blink = sum(_bump(t, c * n - 3, c * n + 3) for c in (0.2, 0.55, 0.85))
        return {
            "mouth_open": float(mouth),
            "smile": float(_bump(t, 0.3 * n, 0.8 * n)),
            "brow_raise": float(_bump(t, 0.18 * n, 0.55 * n)),
            "blink": float(blink),
        }

    def head_pose(self, t: float) -> tuple[float, float, np.ndarray]:
        """(scale, angle in rad, translation (2,) px) at frame ``t``."""
        n = max(self.n_frames - 1, 1)
        phase = 2 * np.pi * t / n
        angle = self.head * np.deg2rad(2.5) * np.sin(phase)
        scale = 1.0 + self.head * 0.02 * np.sin(1.5 * phase)
        shift = self.head * np.array([6.0 * np.sin(phase), 4.0 * np.sin(2 * phase)])
        return float(scale), float(angle), shift

    def displacement(self, points: np.ndarray, t: float,
                     jacobian: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """``D_t(x)`` for (N, 2) frame-0 points → (N, 2) px (and its (N, 2, 2) Jacobian)."""
        pts = np.asarray(points, np.float64)
        prof = self.profile(t)
        weights = np.array([prof[c] for c in self._components])
        active = weights > 0
        out = np.zeros_like(pts)
        jac = np.zeros((len(pts), 2, 2))
        for i in np.flatnonzero(active):
            c, v, k = self._centres[i], self._vectors[i], self._inv2s2[i]
            dx, dy = pts[:, 0] - c[0], pts[:, 1] - c[1]
            g = np.exp(-(dx * dx + dy * dy) * k) * weights[i]
            out[:, 0] += g * v[0]
            out[:, 1] += g * v[1]
            if jacobian:
                h = -2.0 * k * g
                jac[:, 0, 0] += h * v[0] * dx
                jac[:, 0, 1] += h * v[0] * dy
                jac[:, 1, 0] += h * v[1] * dx
                jac[:, 1, 1] += h * v[1] * dy
        return (out, jac) if jacobian else out

    def _similarity(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s, a, shift = self.head_pose(t)
        r = s * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return r, shift

    def forward(self, points: np.ndarray, t: float) -> np.ndarray:
        """Positions in frame ``t`` of (N, 2) frame-0 points, px (float64)."""
        pts = np.asarray(points, np.float64)
        r, shift = self._similarity(t)
        moved = pts + self.displacement(pts, t) - self.centre
        return moved @ r.T + self.centre + shift

    def undo_head(self, points: np.ndarray, t: float) -> np.ndarray:
        """``u = x + D_t(x)`` for frame-``t`` points: the head motion removed, px."""
        r, shift = self._similarity(t)
        return (np.asarray(points, np.float64) - self.centre - shift) @ np.linalg.inv(r).T + self.centre

    def solve_expression(self, u: np.ndarray, t: float, iterations: int = 8,
                         tol: float = 1e-9) -> np.ndarray:
        """Solve ``q + D_t(q) = u`` for (N, 2) ``u`` by Newton's method, px."""
        q = np.asarray(u, np.float64).copy()
        for _ in range(iterations):
            d, jac = self.displacement(q, t, jacobian=True)
            rx, ry = q[:, 0] + d[:, 0] - u[:, 0], q[:, 1] + d[:, 1] - u[:, 1]
            if max(np.abs(rx).max(initial=0), np.abs(ry).max(initial=0)) < tol:
                break
            a, b = 1.0 + jac[:, 0, 0], jac[:, 0, 1]
            c, e = jac[:, 1, 0], 1.0 + jac[:, 1, 1]
            det = a * e - b * c
            q[:, 0] -= (e * rx - b * ry) / det
            q[:, 1] -= (a * ry - c * rx) / det
        return q

    def inverse(self, points: np.ndarray, t: float) -> np.ndarray:
        """Frame-0 positions of (N, 2) frame-``t`` points, px."""
        return self.solve_expression(self.undo_head(points, t), t)
