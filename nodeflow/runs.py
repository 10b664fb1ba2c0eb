"""Running a graph into an output folder, and many clips through one graph.

:func:`run_graph` is what ``nodeflow run`` does: open the folder, run in
streaming or batch mode with a progress bar, and always write
``manifest.json`` (also after a node error or Ctrl-C, with what was written
until then). :func:`run_many` runs one graph per set of inputs (one per
clip), each in its own folder; a failing clip is reported and the others
still run.
"""

from __future__ import annotations

import glob
import json
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from nodeflow import jsonfile
from nodeflow.batch import BatchResult, BatchRunner
from nodeflow.cache import Cache
from nodeflow.errors import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_PARTIAL,
    GraphInvalid,
    NodeflowError,
)
from nodeflow.graph import load_graph
from nodeflow.manifest import build_manifest, now, write_manifest, write_text_atomic
from nodeflow.node import RunContext
from nodeflow.outdir import OutputFolderError, claim
from nodeflow.profile import Profiler
from nodeflow.registry import REGISTRY, Registry
from nodeflow.signals import Interrupted, finalising, handling_signals
from nodeflow.stream import StreamRunner
from nodeflow.threads import limit_threads
from nodeflow.validate import CompiledGraph


@dataclass
class RunOutcome:
    """How one run ended."""

    status: str
    exit_code: int
    out_dir: Path
    error: str | None = None
    profiler: Profiler | None = None
    batch: BatchResult | None = None
    written: list[Path] = field(default_factory=list)
    report: list[str] = field(default_factory=list)
    timestamps: int = 0
    discarded: list[tuple[Path, str]] = field(default_factory=list)
    exception: BaseException | None = None


def run_graph(graph: CompiledGraph, out_dir: str | Path, mode: str = "stream",
              cache: Cache | None = None, progress: bool | None = None,
              strict: bool = False, profile_json: bool = False,
              threads: int | None = 1, replace: bool = False,
              allow_outside: bool = False, stop: Callable[[], bool] | None = None,
              on_outputs: Callable[[int, dict[str, Any]], None] | None = None) -> RunOutcome:
    """Run ``graph`` into ``out_dir`` and write its manifest.

    Parameters
    ----------
    graph : CompiledGraph
    out_dir : str or Path
        Created if missing and locked for the run (:func:`nodeflow.outdir.claim`);
        receives the nodes' files, ``manifest.json`` and, with
        ``profile_json``, ``profile.json``.
    mode : {"stream", "batch"}
    cache : Cache, optional
        Batch mode only.
    progress : bool or None
        Show a progress bar; None shows it when stderr is a terminal.
    strict : bool
        Check every packet against its port type.
    profile_json : bool
        Also write the profile as ``profile.json``.
    threads : int or None
        Threads of the BLAS / OpenMP libraries (via threadpoolctl) and of the
        pools registered in :mod:`nodeflow.threads` (OpenCV's) during the run.
        1 by default: nodes work on small arrays, where extra threads only
        contend for the cores (3x slower seen on 2 cores), and many-clip runs
        parallelise over clips instead. None leaves them.
    replace : bool
        Replace an earlier run in ``out_dir`` (its files are removed first)
        instead of refusing.
    allow_outside : bool
        Let writers write outside ``out_dir``.
    stop : callable, optional
        Asked before every timestamp (stream mode) or node (batch mode); True
        ends the run as interrupted, like Ctrl-C (a batch stopping its clips).
    on_outputs : callable, optional
        Stream mode: called with each timestamp and the graph outputs present
        at it (batch mode returns them in ``outcome.batch``).

    Returns
    -------
    RunOutcome
        ``status`` is ``"ok"``, ``"failed"`` or ``"interrupted"``; errors are
        caught and described (the exception kept in ``exception``), never raised.

    Raises
    ------
    OutputFolderError
        ``out_dir`` cannot be used (nothing was run or written).
    """
    out_dir = Path(out_dir)
    with claim(out_dir, replace) as _, handling_signals():
        return _run_claimed(graph, out_dir, mode, cache, progress, strict, profile_json, threads,
                            allow_outside, stop, on_outputs)


def _run_claimed(graph: CompiledGraph, out_dir: Path, mode: str, cache: Cache | None,
                 progress: bool | None, strict: bool, profile_json: bool, threads: int | None,
                 allow_outside: bool, stop: Callable[[], bool] | None,
                 on_outputs: Callable[[int, dict[str, Any]], None] | None) -> RunOutcome:
    run = RunContext(out_dir, mode, allow_outside=allow_outside)
    profiler = Profiler(mode)
    started = now()
    outcome = RunOutcome("ok", EXIT_OK, out_dir, profiler=profiler, written=run.written,
                         report=run.report)
    cache_status = None
    try:
        with limit_threads(threads):
            if mode == "stream":
                _stream(graph, run, profiler, strict, progress, outcome, stop, on_outputs)
            else:
                outcome.batch = BatchRunner(graph, run, profiler, cache, strict, stop).run()
                cache_status = outcome.batch.status
    except KeyboardInterrupt as exc:
        outcome.exception = exc
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        outcome.status = "interrupted"
        outcome.exit_code = Interrupted(signum).exit_code
        outcome.error = (f"interrupted ({'Ctrl-C' if signum == signal.SIGINT else 'SIGTERM'}); "
                         "the outputs written so far are kept")
    except NodeflowError as exc:
        outcome.status, outcome.exit_code, outcome.error = "failed", exc.exit_code, str(exc)
        outcome.exception = exc
    finally:
        with finalising():
            run.commit()
            outcome.discarded = list(run.discarded)
            profiler.finish()
            summary = profiler.summary()
            if profile_json:
                write_text_atomic(out_dir / "profile.json", jsonfile.dumps(summary))
            write_manifest(out_dir / "manifest.json", build_manifest(
                graph, mode, started, outcome.status, outcome.error, summary, run.written,
                cache_status, out_dir, run.report, run.discarded))
    return outcome


def _stream(graph: CompiledGraph, run: RunContext, profiler: Profiler, strict: bool,
            progress: bool | None, outcome: RunOutcome, stop: Callable[[], bool] | None,
            on_outputs: Callable[[int, dict[str, Any]], None] | None) -> None:
    """Stream the graph with a progress bar; the runner is closed however the loop ends."""
    runner = StreamRunner(graph, run, profiler, strict)
    bar = tqdm(total=runner.total(), unit="frame", desc=graph.spec.name,
               disable=None if progress is None else not progress, leave=False)
    frames = runner.run()
    try:
        for ts, outs in frames:
            if on_outputs is not None:
                on_outputs(ts, outs)
            bar.update()
            if stop is not None and stop():
                raise Interrupted()
    finally:
        frames.close()
        bar.close()
        outcome.timestamps = runner.timestamps_done


def expand_over(text: str) -> tuple[str, list[str]]:
    """``name=a,b,glob*`` → ``("name", [a, b, matches of glob*...])``."""
    name, sep, values = text.partition("=")
    if not sep or not name:
        raise ValueError(f"--over wants NAME=VALUE[,VALUE...], got '{text}'")
    items: list[str] = []
    for part in filter(None, values.split(",")):
        matches = sorted(glob.glob(part)) if glob.has_magic(part) else [part]
        if not matches:
            raise ValueError(f"--over {name}: no file matches '{part}'")
        items.extend(matches)
    return name.strip(), items


def clip_names(values: list[str]) -> list[str]:
    """Folder names for clips: their file stems, made unique with -2, -3, ..."""
    names: list[str] = []
    for value in values:
        base = Path(str(value)).stem or "clip"
        name, n = base, 2
        while name in names:
            name, n = f"{base}-{n}", n + 1
        names.append(name)
    return names


@dataclass
class ClipOutcome:
    """How one clip of a many-clip run ended."""

    name: str
    value: Any
    status: str
    exit_code: int
    out_dir: Path
    error: str | None = None


def run_many(path: str | Path, over_name: str, values: list[Any], out_root: str | Path,
             inputs: dict[str, Any] | None = None, overrides: list[str] | None = None,
             mode: str = "batch", cache: Cache | None = None, progress: bool | None = None,
             registry: Registry = REGISTRY, replace: bool = False,
             allow_outside: bool = False,
             allow_any_include: bool = False) -> tuple[list[ClipOutcome], int]:
    """Run the graph once per value of input ``over_name``, each into its own folder.

    Returns the outcomes and the exit code: 0 when all succeeded, 3 when some
    failed (the others keep their outputs), or the shared code when all failed
    the same way. ``batch.json`` in ``out_root`` lists every clip.
    """
    out_root = Path(out_root)
    results: list[ClipOutcome] = []
    for name, value in zip(clip_names([str(v) for v in values]), values, strict=True):
        out_dir = out_root / name
        clip_inputs = dict(inputs or {}) | {over_name: value}
        try:
            graph = load_graph(path, clip_inputs, overrides, out_dir, registry,
                               allow_any_include=allow_any_include)
        except GraphInvalid as exc:
            results.append(ClipOutcome(name, value, "invalid", exc.exit_code, out_dir, str(exc)))
            continue
        try:
            outcome = run_graph(graph, out_dir, mode, cache, progress, replace=replace,
                                allow_outside=allow_outside)
        except OutputFolderError as exc:
            results.append(ClipOutcome(name, value, "failed", exc.exit_code, out_dir, str(exc)))
            continue
        results.append(ClipOutcome(name, value, outcome.status, outcome.exit_code, out_dir,
                                   outcome.error))
        if outcome.status == "interrupted":
            break
    out_root.mkdir(parents=True, exist_ok=True)
    (out_root / "batch.json").write_text(json.dumps(
        [{"clip": r.name, "input": str(r.value), "status": r.status, "error": r.error,
          "out_dir": str(r.out_dir)} for r in results], indent=2))
    return results, combined_exit_code([(r.status, r.exit_code) for r in results])


def combined_exit_code(outcomes: list[tuple[str, int]]) -> int:
    """Exit code of many runs from their (status, exit code): 0 when all succeeded (or were
    already done), 130 when one was interrupted, 3 when some failed, else the failures' shared code."""
    failed = [(status, code) for status, code in outcomes if status not in ("ok", "done")]
    if not failed:
        return EXIT_OK
    if any(status == "interrupted" for status, _ in failed):
        return EXIT_INTERRUPTED
    if len(failed) < len(outcomes) or len({code for _, code in failed}) > 1:
        return EXIT_PARTIAL
    return failed[0][1]
