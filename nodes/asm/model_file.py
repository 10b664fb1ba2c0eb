"""The trained Active Shape Model and its ``.npz`` file.

The file holds plain arrays plus a JSON header (``meta``) with the format
name and version, the training settings, the data it was trained on and the
names of the held-out validation faces. A file of another format version, or
one that cannot be read, is refused with a message saying so.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from nodeflow_capture.asm.occlusion import CoveredClassifier
from nodeflow_capture.asm.regression import Stage
from nodeflow_capture.asm.shape_model import ShapeModel, Similarity
from nodeflow_capture.errors import InputError

FORMAT = "nodeflow-asm"
FORMAT_VERSION = 2
PATCH_ARRAYS = ("mean", "basis", "inv_var", "inv_rest")
STAGE_ARRAYS = ("feature_mean", "weights", "target_mean")
COVERED_ARRAYS = ("feature_mean", "weights", "target_mean", "scale", "bias")

DEFAULT_MODEL = Path(__file__).resolve().parents[1] / "data" / "asm_ibug68.npz"


def _stored_dtype(key: str) -> type:
    """Half precision (relative error 5e-4) for the two big arrays, the patch basis and the
    regression weights, which keeps the shipped file small; single precision for the rest."""
    return np.float16 if key == "patch_basis" or key.endswith("_weights") else np.float32


def _covered_classifier(arrays: dict) -> CoveredClassifier | None:
    """The covered classifier of a model file's arrays, or None for a file without one.

    Its weights, like the regression stages', are kept in Fortran order: a descriptor times
    them reads each output's weights in one run (a stage's product 12 against 18 µs by rows)."""
    if "covered_bias" not in arrays:
        return None
    return CoveredClassifier(*(arrays[f"covered_{k}"].astype(np.float32, order="F") for k in COVERED_ARRAYS))


@dataclass(frozen=True)
class SearchSettings:
    """How the model is trained and searched.

    Attributes
    ----------
    reference_radius : float
        RMS radius of the face at level 0 of the search, px.
    side_radii : float
        Side of the face crop in reference radii.
    levels : int
        Pyramid levels searched, coarse to fine.
    half : int
        Profile half-length k (profiles have 2k + 1 values), px of its level.
    reach : int
        Offsets -reach..reach tried along each normal, px of its level.
    iterations : int
        Most search iterations per level.
    converged : float
        A level stops when this share of landmarks moved at most one pixel.
    profile : str
        "2d" (gradient patches searched over a grid at the finest level, 1D
        profiles at the coarser ones, as in Milborrow & Nicolls 2008; default)
        or "1d" (the classical derivative profiles along the normals throughout).
    patch_half : int
        Half-size of the 2D patches, px of their level.
    patch_reach : int
        2D offsets -reach..reach in both directions, px of their level.
    patch_components : int
        PCA directions kept in each patch model.
    stages : tuple of (int, int)
        Regression stages as (pyramid level, HOG cell size px); empty for none.
    hog_cells : int
        HOG cells per side around each landmark in the regression stages.
    starts_per_face : int
        Random starting shapes per training shape for the regression stages.
    occluded_starts : int
        More starts per training shape on a copy of it with a random occluder
        in front (0: no occluded training, no covered classifier).
    start_spread : float
        Factor on the measured start-pose covariance when drawing training starts.
    regression_ridge : float
        Ridge of the regression stages, share of the mean feature variance.
    search : str
        "regression" (default), "profiles" (classical) or "regression+profiles".
    """

    reference_radius: float = 40.0
    side_radii: float = 6.0
    levels: int = 3
    half: int = 6
    reach: int = 4
    iterations: int = 4
    converged: float = 0.9
    profile: str = "2d"
    patch_half: int = 5
    patch_reach: int = 2
    patch_components: int = 20
    stages: tuple = ((1, 4), (1, 4), (1, 3), (0, 4), (0, 3))
    hog_cells: int = 3
    starts_per_face: int = 12
    occluded_starts: int = 4
    start_spread: float = 1.5
    regression_ridge: float = 3.0
    search: str = "regression"


@dataclass(frozen=True)
class ASMModel:
    """Shape model, per-level profile models, per-detector box shapes and provenance.

    Attributes
    ----------
    shape_model : ShapeModel
    profile_mean : (L, N, P) float
    profile_inv_cov : (L, N, P, P) float
    patch_model : dict
        The finest level's 2D patch model (:func:`nodeflow_capture.asm.patches.train_patch_model`).
    box_shapes : dict of str to (N, 2)
        Mean shape in each detector kind's box (origin at its corner, unit = its width).
    settings : SearchSettings
    meta : dict
        Provenance: data folder, counts, validation names, variance kept, score statistics.
    stages : list of Stage
        Regression stages (:mod:`nodeflow_capture.asm.regression`), run before the profile search.
    basis : (2N, C) float
        Their correction basis.
    covered : CoveredClassifier, optional
        Which landmarks are covered, from the last stage's descriptors
        (:mod:`nodeflow_capture.asm.occlusion`).
    """

    shape_model: ShapeModel
    profile_mean: np.ndarray
    profile_inv_cov: np.ndarray
    patch_model: dict
    box_shapes: dict
    settings: SearchSettings
    meta: dict = field(default_factory=dict)
    stages: list = field(default_factory=list)
    basis: np.ndarray | None = None
    covered: CoveredClassifier | None = None

    @cached_property
    def frontal_fit(self) -> tuple[Similarity, np.ndarray]:
        """The shape model's fit (pose, parameters) of the frontal box shape. The fit commutes with
        similarities, so a similarity ``S`` of the box shape fits as ``(S ∘ pose, parameters)``."""
        return self.shape_model.fit(self.box_shapes["frontal"])

    def save(self, path: Path) -> None:
        """Write the model to ``path`` (.npz, compressed)."""
        header = {"format": FORMAT, "format_version": FORMAT_VERSION,
                  "settings": self.settings.__dict__, "limit": self.shape_model.limit,
                  "box_kinds": sorted(self.box_shapes), **self.meta}
        arrays = {"mean": self.shape_model.mean, "modes": self.shape_model.modes,
                  "variances": self.shape_model.variances, "profile_mean": self.profile_mean,
                  "profile_inv_cov": self.profile_inv_cov}
        arrays.update({f"box_{k}": v for k, v in self.box_shapes.items()})
        arrays.update({f"patch_{k}": v for k, v in self.patch_model.items()})
        for i, stage in enumerate(self.stages):
            arrays.update({f"stage{i}_{k}": getattr(stage, k) for k in STAGE_ARRAYS})
        if self.basis is not None:
            arrays["basis"] = self.basis
        if self.covered is not None:
            arrays.update({f"covered_{k}": getattr(self.covered, k) for k in COVERED_ARRAYS})
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:
            np.savez_compressed(fh, meta=np.array(json.dumps(header)),
                                **{k: v.astype(_stored_dtype(k)) for k, v in arrays.items()})

    @classmethod
    def load(cls, path: str | Path | None = None) -> ASMModel:
        """Read a model file (the shipped default when ``path`` is None), refusing foreign ones."""
        path = DEFAULT_MODEL if path is None else Path(path)
        if not path.is_file():
            raise InputError(f"ASM model file {path} does not exist (train one with `nodeflow asm train`)")
        try:
            with np.load(path, allow_pickle=False) as z:
                header = json.loads(str(z["meta"]))
                arrays = {k: z[k].astype(np.float64) for k in z.files if k != "meta"}
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError, EOFError) as exc:
            raise InputError(f"{path}: not a readable ASM model file ({type(exc).__name__}: {exc})") from exc
        if header.get("format") != FORMAT:
            raise InputError(f"{path}: not an ASM model file (format {header.get('format')!r}, "
                            f"expected {FORMAT!r})")
        if header.get("format_version") != FORMAT_VERSION:
            raise InputError(f"{path}: ASM model format version {header.get('format_version')}, this "
                            f"nodeflow reads version {FORMAT_VERSION}; retrain it with `nodeflow asm train`")
        try:
            settings = SearchSettings(**{**header["settings"],
                                         "stages": tuple(tuple(st) for st in header["settings"]["stages"])})
            shape = ShapeModel(arrays["mean"], arrays["modes"], arrays["variances"],
                               float(header["limit"]))
            boxes = {k: arrays[f"box_{k}"] for k in header["box_kinds"]}
            patches = {k: arrays[f"patch_{k}"].astype(np.float32) for k in PATCH_ARRAYS}
            stages = [Stage(int(level), int(cell), settings.hog_cells,
                            *(arrays[f"stage{i}_{k}"].astype(np.float32, order="F") for k in STAGE_ARRAYS))
                      for i, (level, cell) in enumerate(settings.stages)]
            model = cls(shape, arrays["profile_mean"], arrays["profile_inv_cov"], patches, boxes, settings,
                        {k: v for k, v in header.items()
                         if k not in ("format", "format_version", "settings", "limit", "box_kinds")},
                        stages, arrays.get("basis"), _covered_classifier(arrays))
        except (KeyError, TypeError) as exc:
            raise InputError(f"{path}: ASM model file is incomplete (missing {exc})") from exc
        n, p = model.profile_mean.shape[1:]
        if (model.profile_mean.shape[0] != settings.levels or p != 2 * settings.half + 1
                or model.profile_inv_cov.shape != (settings.levels, n, p, p) or shape.mean.shape != (n, 2)):
            raise InputError(f"{path}: ASM model arrays do not agree with its settings")
        return model
