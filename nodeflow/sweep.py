"""Sweeps for ``nodeflow ablate``: a base graph, variants and clips, run in every combination.

A sweep file (YAML)::

    sweep: capture                      # name
    graph: synthetic.yaml               # base graph, relative to this file
    mode: batch                         # stream or batch (batch reuses cached shared parts)
    inputs: {frames: 120}               # inputs of every run (that its graph declares)
    clips:                              # name -> inputs of that clip
      astronaut: {}
      fast mouth: {fast_mouth: true}
      helen photo: {inputs: {image: /data/x.jpg}, needs: /data/x.jpg}   # skipped when missing
      real clip: {graph: real.yaml, kind: real, inputs: {video: /data/c.mp4}}   # its own graph
    variants:                           # name -> what changes
      full: {}
      LK + Laplacian: {inputs: {core: core_lk_laplacian.yaml}}
      triangle sum: {set: [capture/lm.data_term=triangle_sum]}
      λ: {grid: {capture/lm.lam: [0, 1, 10]}}     # one variant per value: "λ capture/lm.lam=0", ...
    report:
      file: metrics.json                # what each run writes
      columns: {vertex median: vertex_error_px.median}   # label -> dotted key in that file
      over_time: per_frame_median_px    # optional: a per-frame list, plotted against the frame
      histogram: vertex_error_histogram # optional: {edges, counts}, plotted as cumulative curves

``needs`` is relative to the sweep file; in input values, ``${sweep_dir}``
is the sweep file's folder. A clip's ``graph`` (relative to the sweep file)
replaces the base graph for that clip — another kind of clip, such as real
footage scored against reference landmarks; a variant whose ``inputs`` that
graph does not declare is not run on it (listed as not applicable). The
report has one table per clip ``kind`` (default: the clip's graph name).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from nodeflow.errors import EXIT_INVALID, NodeflowError
from nodeflow.executors import Task


class SweepInvalid(NodeflowError):
    """A sweep file that cannot be read or does not follow the schema."""

    exit_code = EXIT_INVALID


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Clip(_Strict):
    inputs: dict[str, Any] = Field(default_factory=dict)
    needs: str | None = None
    graph: str | None = None
    kind: str | None = None


class Variant(_Strict):
    inputs: dict[str, Any] = Field(default_factory=dict)
    set: list[str] = Field(default_factory=list)
    grid: dict[str, list[Any]] = Field(default_factory=dict)


class Report(_Strict):
    file: str = "metrics.json"
    columns: dict[str, str] = Field(default_factory=dict)
    over_time: str | None = None
    histogram: str | None = None


class SweepSpec(_Strict):
    sweep: str
    graph: str
    mode: str = Field("batch", pattern="^(stream|batch)$")
    inputs: dict[str, Any] = Field(default_factory=dict)
    clips: dict[str, Clip | dict[str, Any]]
    variants: dict[str, Variant]
    report: Report = Field(default_factory=Report)


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep: its spec, where it lives, and the clips it skips (missing data)."""

    spec: SweepSpec
    path: Path
    skipped: dict[str, str]

    @property
    def graph(self) -> Path:
        return (self.path.parent / self.spec.graph).resolve()

    def clip_graph(self, name: str) -> Path:
        """The graph a clip runs through: its own ``graph``, else the sweep's."""
        clip = self.spec.clips[name]
        own = clip.graph if isinstance(clip, Clip) else None
        return (self.path.parent / own).resolve() if own else self.graph

    def clip_kind(self, name: str) -> str:
        """The clip's ``kind`` (its table in the report): given, else its graph's file name without .yaml."""
        clip = self.spec.clips[name]
        given = clip.kind if isinstance(clip, Clip) else None
        return given or self.clip_graph(name).stem

    def not_applicable(self) -> dict[tuple[str, str], str]:
        """(variant, clip) -> why it is not run: the clip's graph lacks an input the variant sets."""
        out = {}
        for variant, (v_inputs, _) in self.variants().items():
            for clip in self.clips():
                declared = _declared_inputs(self.clip_graph(clip))
                missing = sorted(set(v_inputs) - declared)
                if missing:
                    out[(variant, clip)] = (f"{self.clip_graph(clip).name} has no input "
                                            f"{', '.join(repr(m) for m in missing)}")
        return out

    def clips(self) -> dict[str, dict[str, Any]]:
        """Clip name -> inputs, for the clips whose data is there."""
        out = {}
        for name, clip in self.spec.clips.items():
            if name not in self.skipped:
                out[name] = self._expand(clip.inputs if isinstance(clip, Clip) else clip)
        return out

    def _expand(self, inputs: dict[str, Any]) -> dict[str, Any]:
        folder = str(self.path.parent.resolve())
        return {k: v.replace("${sweep_dir}", folder) if isinstance(v, str) else v for k, v in inputs.items()}

    def variants(self) -> dict[str, tuple[dict[str, Any], list[str]]]:
        """Variant name -> (inputs, overrides), grids expanded to one variant per combination."""
        out: dict[str, tuple[dict[str, Any], list[str]]] = {}
        for name, v in self.spec.variants.items():
            if not v.grid:
                out[name] = (dict(v.inputs), list(v.set))
                continue
            keys = list(v.grid)
            for values in itertools.product(*(v.grid[k] for k in keys)):
                sets = [f"{k}={val}" for k, val in zip(keys, values, strict=True)]
                out[f"{name} {', '.join(sets)}"] = (dict(v.inputs), list(v.set) + sets)
        return out

    def tasks(self, out_root: Path, cache_dir: Path | None) -> list[Task]:
        """One task per (variant, clip), into ``out_root/<variant>/<clip>/``."""
        tasks = []
        shared, clips, skip = self._expand(self.spec.inputs), self.clips(), self.not_applicable()
        for vi, (variant, (v_inputs, overrides)) in enumerate(self.variants().items()):
            for ci, (clip, c_inputs) in enumerate(clips.items()):
                if (variant, clip) in skip:
                    continue
                graph = self.clip_graph(clip)
                out_dir = out_root / f"v{vi:02d}_{_slug(variant)}" / f"c{ci:02d}_{_slug(clip)}"
                declared = _declared_inputs(graph)
                inputs = {**{k: v for k, v in shared.items() if k in declared}, **c_inputs,
                          **self._expand(v_inputs)}
                tasks.append(Task(str(graph), inputs,
                                  tuple(overrides), str(out_dir), self.spec.mode,
                                  None if cache_dir is None else str(cache_dir), True,
                                  {"variant": variant, "clip": clip}))
        return tasks


def _declared_inputs(graph: Path) -> set[str]:
    """The names in a graph file's ``inputs:`` section (empty when it cannot be read)."""
    try:
        doc = yaml.safe_load(graph.read_text())
    except (OSError, yaml.YAMLError):
        return set()
    inputs = doc.get("inputs") if isinstance(doc, dict) else None
    return set(inputs) if isinstance(inputs, dict) else set()


def _slug(text: str) -> str:
    keep = "".join(c if c.isalnum() or c in "-_.=" else "_" for c in text)
    return "_".join(filter(None, keep.split("_")))[:60] or "x"


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; clips whose ``needs`` path is missing are skipped (and listed)."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise SweepInvalid(f"cannot read sweep file {path}: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise SweepInvalid(f"{path}: not valid YAML: {exc}") from exc
    try:
        spec = SweepSpec.model_validate(doc)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors())
        raise SweepInvalid(f"{path}: {problems}") from exc
    graph = (path.parent / spec.graph)
    if not graph.is_file():
        raise SweepInvalid(f"{path}: base graph {graph} does not exist")
    if not spec.variants or not spec.clips:
        raise SweepInvalid(f"{path}: a sweep needs at least one variant and one clip")
    skipped = {}
    for name, clip in spec.clips.items():
        if isinstance(clip, Clip) and clip.graph and not (path.parent / clip.graph).is_file():
            raise SweepInvalid(f"{path}: clip '{name}': graph {path.parent / clip.graph} does not exist")
        if isinstance(clip, Clip) and clip.needs and not (path.parent / clip.needs).exists():
            skipped[name] = f"needs {clip.needs}, which is not there"
    return Sweep(spec, path, skipped)
