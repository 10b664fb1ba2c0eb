"""Many runs of graphs, one per clip or per sweep cell, on a local loop or a Dask cluster.

A :class:`Task` names a graph, its inputs and overrides, and the folder it
runs into; :func:`run_task` runs one (importable, so Dask workers — separate
processes — can run it) and returns a plain dict that never raises: a clip
that fails is reported with its error and the others go on. A task whose
folder already holds a successful run of the same graph, inputs and
overrides — and the same code: every node's type, source and resolved
parameters (:func:`graph_token`) — is skipped (``status: "done"``) unless
forced.

Executors: ``local`` (one after the other in this process) and ``dask``
(``dask.distributed``: a :class:`~distributed.LocalCluster` of worker
processes, one thread each, or the scheduler at ``address``).
"""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from tqdm import tqdm

from nodeflow.cache import Cache, code_hash, digest, file_token
from nodeflow.errors import EXIT_INVALID, EXIT_RUNTIME, GraphInvalid, NodeflowError, UsageError
from nodeflow.graph import load_graph
from nodeflow.runs import combined_exit_code, run_graph
from nodeflow.signals import Interrupted, finalising, handling_signals, stop_requested
from nodeflow.validate import CompiledGraph

TASK_FILE = "task.json"
ATTEMPTS_FILE = ".attempts"
TRIM_BYTES = 128 * 2**20


@dataclass(frozen=True)
class Task:
    """One run: ``graph`` with ``inputs`` and ``overrides`` into ``out_dir``.

    ``labels`` (clip, variant) travel with the result for reports.
    """

    graph: str
    inputs: dict[str, Any]
    overrides: tuple[str, ...]
    out_dir: str
    mode: str = "stream"
    cache_dir: str | None = None
    profile: bool = True
    labels: dict[str, str] = field(default_factory=dict)
    stop_file: str | None = None

    def identity(self, graph: CompiledGraph) -> dict[str, Any]:
        """What makes a finished run of this task reusable: also the size and mtime of input files,
        and the :func:`graph_token` of its compiled ``graph``.

        A clip replaced by other content (same name), an edited node module, an
        included graph file or a changed default parameter therefore run again.
        """
        return {"graph": str(Path(self.graph).resolve()),
                "inputs": {k: str(v) for k, v in self.inputs.items()},
                "files": {k: file_token(v)[1:] for k, v in self.inputs.items() if _is_file(v)},
                "overrides": list(self.overrides), "mode": self.mode, "code": graph_token(graph)}


def graph_token(graph: CompiledGraph) -> str:
    """Digest of what a compiled graph runs: per node its id, type, code (:func:`code_hash`),
    version, resolved parameters and input edges."""
    return digest([[nid, cn.cls.type_name, code_hash(cn.cls), cn.cls.version,
                    cn.params.model_dump(mode="json"),
                    sorted([port, e.src, e.src_port, e.back_edge, e.latest] for port, e in cn.inputs.items())]
                   for nid, cn in graph.nodes.items()])


def _is_file(value: Any) -> bool:
    try:
        return isinstance(value, str | Path) and Path(value).is_file()
    except (OSError, ValueError):
        return False


def is_done(task: Task) -> bool:
    """Whether ``task.out_dir`` holds a successful run of this same task, by this same code."""
    folder = Path(task.out_dir)
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
        recorded = json.loads((folder / TASK_FILE).read_text())
    except (OSError, json.JSONDecodeError):
        return False
    if manifest.get("status") != "ok" or recorded.get("code") is None:
        return False
    try:
        graph = load_graph(task.graph, task.inputs, list(task.overrides), folder)
    except NodeflowError:
        return False
    return recorded == task.identity(graph)


def run_task(task: Task, force: bool = False) -> dict[str, Any]:
    """Run one task; returns ``{labels, out_dir, status, exit_code, error, seconds, frames, host, retries}``.

    ``retries`` counts earlier starts of this task that never finished — a
    Dask worker that died running it (the scheduler then runs it again
    elsewhere) — kept in ``.attempts`` in its folder until it ends.
    """
    t0 = time.perf_counter()
    result: dict[str, Any] = {**task.labels, "out_dir": task.out_dir, "host": socket.gethostname()}
    if not force and is_done(task):
        return {**result, "status": "done", "exit_code": 0, "error": None, "seconds": 0.0}
    if task.stop_file and Path(task.stop_file).exists():
        return {**result, "status": "pending", "exit_code": None,
                "error": "not run: the batch was stopped", "seconds": 0.0}
    folder = Path(task.out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / TASK_FILE).unlink(missing_ok=True)
    result["retries"] = _count_attempt(folder) - 1
    try:
        graph = load_graph(task.graph, task.inputs, list(task.overrides), folder)
        cache = Cache(task.cache_dir) if task.mode == "batch" and task.cache_dir else None
        stop = (lambda: Path(task.stop_file).exists()) if task.stop_file else None
        outcome = run_graph(graph, folder, task.mode, cache, progress=False, profile_json=task.profile,
                            replace=True, stop=stop)
        result.update(status=outcome.status, exit_code=outcome.exit_code, error=outcome.error,
                      frames=outcome.timestamps)
        if outcome.batch is not None:
            result["cached"] = sorted(n for n, s in outcome.batch.status.items() if s == "cached")
    except GraphInvalid as exc:
        result.update(status="invalid", exit_code=EXIT_INVALID, error=str(exc))
    except NodeflowError as exc:
        result.update(status="failed", exit_code=exc.exit_code, error=str(exc))
    except Exception as exc:
        result.update(status="failed", exit_code=EXIT_RUNTIME, error=f"{type(exc).__name__}: {exc}")
    if result["status"] == "ok":
        (folder / TASK_FILE).write_text(json.dumps(task.identity(graph), indent=1))
    (folder / ATTEMPTS_FILE).unlink(missing_ok=True)
    result["seconds"] = round(time.perf_counter() - t0, 3)
    return result


def _count_attempt(folder: Path) -> int:
    """This start of a task in ``folder``: 1, or more when a worker died running it before."""
    path = folder / ATTEMPTS_FILE
    try:
        attempt = int(path.read_text()) + 1
    except (OSError, ValueError):
        attempt = 1
    path.write_text(str(attempt))
    return attempt


class LocalExecutor:
    """Runs the tasks one after the other in this process."""

    name = "local"

    def map(self, tasks: list[Task], force: bool) -> Iterator[dict[str, Any]]:
        for task in tasks:
            yield run_task(task, force)
            if stop_requested() is not None:
                return

    def stop(self) -> list[dict[str, Any]]:
        """Nothing runs once ``map`` has returned: no clip is in flight."""
        return []

    def close(self) -> None:
        """Nothing to release."""


class DaskExecutor:
    """Runs the tasks on a ``dask.distributed`` cluster (a local one of ``workers`` processes by default)."""

    name = "dask"

    def __init__(self, workers: int = 2, address: str | None = None):
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise UsageError("--executor dask needs dask.distributed, an optional dependency: "
                             "pip install 'nodeflow-capture[dask]' (or pip install distributed)") from exc
        self._cluster = None
        self._futures: dict[Any, Task] = {}
        if address is None:
            # Dask starts workers with MALLOC_TRIM_THRESHOLD_=64 KiB: glibc then returns every
            # large temporary (a frame, a warp map) to the OS and maps it again, which made the
            # capture 1.8x slower per clip here; 128 MiB keeps them.
            with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": TRIM_BYTES}):
                self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                             dashboard_address=None)
            self.client = Client(self._cluster)
        else:
            try:
                self.client = Client(address, timeout=10)
            except OSError as exc:
                raise NodeflowError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc

    def map(self, tasks: list[Task], force: bool) -> Iterator[dict[str, Any]]:
        from distributed import as_completed

        self._futures = {self.client.submit(run_task, t, force, pure=False): t for t in tasks}
        for future in as_completed(list(self._futures)):
            task = self._futures.pop(future)
            yield self._result(future, task)

    def _result(self, future: Any, task: Task) -> dict[str, Any]:
        try:
            return future.result()
        except Exception as exc:
            return {**task.labels, "out_dir": task.out_dir, "status": "failed",
                    "exit_code": EXIT_RUNTIME, "error": f"worker failed: {type(exc).__name__}: {exc}",
                    "seconds": None}

    def stop(self) -> list[dict[str, Any]]:
        """Cancel the clips not started; wait for the running ones (told to stop by the stop file)."""
        from distributed import wait

        processing = {key for keys in self.client.processing().values() for key in keys}
        running = [f for f in self._futures if f.key in processing]
        pending = [f for f in self._futures if f.key not in processing]
        self.client.cancel(pending)
        wait(running, timeout=120)
        results = [self._result(f, self._futures[f]) for f in running if f.done()]
        self._futures = {}
        return results

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(name: str, workers: int = 2, address: str | None = None) -> LocalExecutor | DaskExecutor:
    if name == "local":
        return LocalExecutor()
    if name == "dask":
        return DaskExecutor(workers, address)
    raise NodeflowError(f"unknown executor '{name}' (local or dask)")


def run_tasks(tasks: list[Task], executor: LocalExecutor | DaskExecutor, force: bool = False,
              progress: bool | None = None, desc: str = "runs",
              stop_file: Path | None = None) -> list[dict[str, Any]]:
    """Every task through ``executor`` with a progress bar; results in task order.

    Ctrl-C or SIGTERM stops the batch: the running clips end as
    ``interrupted`` (with their manifests; on Dask through ``stop_file``,
    which every task watches), the clips not started are ``pending``.
    """
    if stop_file is not None:
        stop_file.unlink(missing_ok=True)
        tasks = [replace(t, stop_file=str(stop_file)) for t in tasks]
    order = {t.out_dir: i for i, t in enumerate(tasks)}
    results: list[dict[str, Any]] = []
    disable = None if progress is None else not progress
    with handling_signals(), tqdm(total=len(tasks), desc=desc, unit="run", disable=disable) as bar:
        try:
            for result in executor.map(tasks, force):
                results.append(result)
                bar.set_postfix_str(f"{result.get('status')}: {Path(result['out_dir']).name}")
                bar.update()
        except KeyboardInterrupt:
            with finalising():
                if stop_file is not None:
                    stop_file.parent.mkdir(parents=True, exist_ok=True)
                    stop_file.touch()
                results.extend(executor.stop())
        finally:
            if stop_file is not None:
                stop_file.unlink(missing_ok=True)
    finished = {r["out_dir"] for r in results}
    for task in tasks:
        if task.out_dir not in finished:
            results.append({**task.labels, "out_dir": task.out_dir, "status": "pending",
                            "exit_code": None, "error": "not run: the batch was stopped",
                            "seconds": None})
    return sorted(results, key=lambda r: order[r["out_dir"]])


def exit_code(results: list[dict[str, Any]]) -> int:
    """The exit code of these runs (:func:`nodeflow.runs.combined_exit_code`); 130/143 when stopped."""
    signum = stop_requested()
    if signum is not None:
        return Interrupted(signum).exit_code
    return combined_exit_code([(r["status"], r["exit_code"]) for r in results])


def write_summary(results: list[dict[str, Any]], path: Path, executor: str) -> None:
    """``batch.json``: every run's labels, folder, status and error."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"executor": executor, "runs": results}, indent=1, default=str))

