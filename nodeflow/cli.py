"""The ``nodeflow`` command: run, batch, ablate, validate, nodes, graph, schema, and plugin commands.

A package adds commands through an entry point in the group
``nodeflow.commands``: a function ``register(subparsers)`` that adds its
sub-parsers and sets ``handler`` (a function of the parsed arguments that
returns the exit code) with ``set_defaults``.

Errors are printed as messages naming what is wrong and where, with exit
codes: 0 ok, 1 a node failed, 2 the graph or the command line is invalid,
3 some clips of a many-clip run failed, 130 interrupted. ``--debug`` shows
the traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import sys
import warnings
from dataclasses import replace
from pathlib import Path

from nodeflow import __version__
from nodeflow.ablation_report import write_report
from nodeflow.api import graph_path
from nodeflow.cache import Cache, default_cache_dir
from nodeflow.checks import check_file
from nodeflow.describe import describe_all, describe_markdown, describe_text
from nodeflow.draw import to_dot, to_mermaid, to_png
from nodeflow.errors import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUNTIME,
    NodeflowError,
    UsageError,
    is_message,
    suggest,
)
from nodeflow.executors import Task, exit_code, make_executor, run_tasks, write_summary
from nodeflow.graph import load_graph
from nodeflow.registry import REGISTRY
from nodeflow.runs import clip_names, expand_over, run_graph, run_many
from nodeflow.schema import graph_schema
from nodeflow.spec import load_spec
from nodeflow.sweep import load_sweep

COMMAND_ENTRY_POINTS = "nodeflow.commands"


def _pairs(items: list[str], flag: str) -> dict[str, str]:
    values = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"{flag} wants NAME=VALUE, got '{item}'")
        values[name.strip()] = value
    return values


def _add_graph_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("graph", type=Path, help="graph file (YAML), or a shipped graph's name (demo, capture2d)")
    p.add_argument("-i", "--input", action="append", default=[], metavar="NAME=VALUE",
                   help="value of a graph input (repeatable)")
    p.add_argument("-s", "--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="override a parameter, or swap a node type with NODE.type=TYPE")
    p.add_argument("--allow-any-include", action="store_true",
                   help="let include: name files outside the graph's folder and the shipped graphs")


def _add_executor_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mode", choices=("stream", "batch"), default=None,
                   help="run mode of every run (default: stream for batch, the sweep's for ablate)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="one after the other here, or on a Dask cluster")
    p.add_argument("--workers", type=int, default=2, help="local Dask cluster size (default 2)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler instead of a local cluster (tcp://host:8786)")
    _add_cache_args(p)
    p.add_argument("--force", action="store_true", help="re-run clips whose folder holds a finished run")


def _add_cache_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cache-dir", type=Path, default=None,
                   help=f"batch cache folder (default {default_cache_dir()})")
    p.add_argument("--no-cache", action="store_true", help="batch mode without the cache")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nodeflow", description=__doc__.split("\n\n")[0])
    parser.add_argument("--version", action="version", version=f"nodeflow {__version__}")
    for flag, help_text in GLOBAL_FLAGS.items():
        parser.add_argument(*flag, action="store_true", help=help_text)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="run a graph", description="Run a graph into an output folder.")
    _add_graph_args(run)
    run.add_argument("-o", "--out", type=Path, help="output folder (default runs/<graph name>)")
    run.add_argument("--mode", choices=("stream", "batch"), default="stream",
                     help="frame by frame (default) or whole clips with caching")
    run.add_argument("--over", metavar="NAME=V1,V2|GLOB",
                     help="run once per value of input NAME (many clips), each in OUT/<clip>/")
    run.add_argument("--profile", action="store_true",
                     help="print per-node timings and write profile.json")
    _add_cache_args(run)
    run.add_argument("--strict", action="store_true", help="type-check every packet")
    run.add_argument("--threads", type=int, default=1, metavar="N",
                     help="native threads during the run: BLAS/OpenMP and the pools packages register "
                          "(OpenCV's); default 1, 0 = the libraries' default")
    run.add_argument("--force", action="store_true",
                     help="replace an earlier run in the output folder (its files are removed first)")
    run.add_argument("--allow-outside", action="store_true",
                     help="let writers write outside the output folder (absolute or '..' paths)")

    batch = sub.add_parser("batch", help="run many clips through one graph (local or Dask)",
                           description="Run one graph per clip, each into OUT/<clip>/ with its manifest.")
    _add_graph_args(batch)
    batch.add_argument("clips", nargs="+", help="clips (files or globs), the value of the clip input")
    batch.add_argument("--clip-input", default=None, metavar="NAME",
                       help="graph input that takes the clip (default: the graph's only required input)")
    batch.add_argument("-o", "--out", type=Path, help="output folder (default runs/<graph name>)")
    _add_executor_args(batch)

    ablate = sub.add_parser("ablate", help="run a sweep of variants over clips and report",
                            description="Run every variant of a sweep file on every clip; write tables "
                                        "and plots.")
    ablate.add_argument("sweep", type=Path, help="sweep file (YAML)")
    ablate.add_argument("-o", "--out", type=Path, help="output folder (default runs/ablate/<sweep name>)")
    _add_executor_args(ablate)

    val = sub.add_parser("validate", help="check a graph and list every problem")
    _add_graph_args(val)

    nodes = sub.add_parser("nodes", help="list registered node types with ports and params")
    nodes.add_argument("types", nargs="*", help="only these types")
    nodes.add_argument("--format", choices=("text", "json", "markdown"), default="text")
    nodes.add_argument("-o", "--out", type=Path, help="write to this file instead of stdout")

    draw = sub.add_parser("graph", help="draw a graph as DOT or Mermaid")
    _add_graph_args(draw)
    draw.add_argument("--format", choices=("dot", "mermaid", "png"), default="dot")
    draw.add_argument("-o", "--out", type=Path, help="write to this file instead of stdout")

    cache = sub.add_parser("cache", help="see or clear the batch cache")
    cache.add_argument("action", choices=("info", "clear"),
                       help="info: where it is and its size; clear: empty it")
    cache.add_argument("--cache-dir", type=Path, default=None,
                       help=f"cache folder (default {default_cache_dir()})")

    schema = sub.add_parser("schema", help="JSON Schema of graph files, for editors")
    schema.add_argument("-o", "--out", type=Path, help="write to this file instead of stdout")
    for entry in importlib.metadata.entry_points(group=COMMAND_ENTRY_POINTS):
        try:
            entry.load()(sub)
        except Exception as exc:
            warnings.warn(f"nodeflow command plugin '{entry.name}' ({entry.value}) failed to load: {exc}",
                          stacklevel=1)
    _debug_anywhere(sub)
    return parser


GLOBAL_FLAGS = {
    ("--debug",): "show tracebacks of internal errors",
    ("-q", "--quiet"): "print errors only (no progress bar, report or list of files)",
    ("-v", "--verbose"): "also print the graph, the output folder and the per-node timings",
}


def _debug_anywhere(sub: argparse._SubParsersAction) -> None:
    """Accept ``--debug``, ``-q`` and ``-v`` after the subcommand (and its sub-subcommands) too."""
    for parser in sub.choices.values():
        taken = {option for action in parser._actions for option in action.option_strings}
        for flag, help_text in GLOBAL_FLAGS.items():
            free = [f for f in flag if f not in taken]
            if free:
                parser.add_argument(*free, dest=flag[-1].lstrip("-"), action="store_true",
                                    default=argparse.SUPPRESS, help=help_text)
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                _debug_anywhere(action)


def _say(args: argparse.Namespace, text: str) -> None:
    """Print ``text`` unless ``-q``."""
    if not args.quiet:
        print(text)


def _emit(text: str, out: Path | None) -> None:
    if out is None:
        sys.stdout.write(text)
    else:
        out.write_text(text)
        print(f"wrote {out}", file=sys.stderr)


def written_lines(paths: list[Path], out_dir: Path, fold_above: int = 5) -> list[str]:
    """One ``wrote PATH`` line per file; a sub-folder of the run with many files is one line."""
    by_folder: dict[Path, list[Path]] = {}
    for path in paths:
        by_folder.setdefault(path.parent, []).append(path)
    lines, folded = [], set()
    for path in paths:
        folder = path.parent
        if folder != Path(out_dir) and len(by_folder[folder]) > fold_above:
            if folder not in folded:
                folded.add(folder)
                lines.append(f"wrote {folder}/ ({len(by_folder[folder])} files)")
            continue
        lines.append(f"wrote {path}")
    return lines


def _graph_file(args: argparse.Namespace) -> None:
    """``args.graph`` as a file: a path, or a shipped graph's name (``demo``, ``ablations/real``)."""
    args.graph = graph_path(args.graph)


def _cmd_run(args: argparse.Namespace) -> int:
    _graph_file(args)
    inputs = _pairs(args.input, "-i")
    cache = None if args.no_cache or args.mode != "batch" else Cache(args.cache_dir)
    progress = False if args.no_progress or args.quiet else None
    if args.over:
        try:
            name, values = expand_over(args.over)
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
        out_root = args.out or Path("runs") / args.graph.stem
        results, code = run_many(args.graph, name, values, out_root, inputs, args.set,
                                 args.mode, cache, progress, replace=args.force,
                                 allow_outside=args.allow_outside,
                                 allow_any_include=args.allow_any_include)
        for r in results:
            line = f"{r.status:>11}  {r.name}  -> {r.out_dir}"
            print(line + (f"\n             {r.error}" if r.error else ""))
        ok = sum(r.status == "ok" for r in results)
        print(f"{ok} of {len(results)} clips succeeded; summary in {out_root / 'batch.json'}")
        return code
    anywhere = args.allow_any_include
    graph = load_graph(args.graph, inputs, args.set, args.out, allow_any_include=anywhere)
    out_dir = args.out or Path("runs") / graph.spec.name
    if args.out is None:
        graph = load_graph(args.graph, inputs, args.set, out_dir, allow_any_include=anywhere)
    if args.verbose:
        print(f"graph {graph.spec.file} ({len(graph.nodes)} nodes), {args.mode} mode, into {out_dir}")
    outcome = run_graph(graph, out_dir, args.mode, cache, progress, args.strict, args.profile,
                        args.threads or None, replace=args.force, allow_outside=args.allow_outside)
    if (args.profile or args.verbose) and outcome.profiler is not None and not args.quiet:
        print(outcome.profiler.table())
    if outcome.batch is not None:
        cached = [n for n, s in outcome.batch.status.items() if s == "cached"]
        _say(args, f"{len(outcome.batch.status) - len(cached)} nodes ran, {len(cached)} from cache"
             + (f" ({', '.join(cached)})" if cached else ""))
    for line in outcome.report:
        _say(args, line)
    for line in written_lines(outcome.written, out_dir):
        _say(args, line)
    by_reason: dict[str, list[Path]] = {}
    for path, why in outcome.discarded:
        by_reason.setdefault(why, []).append(path)
    for why, paths in by_reason.items():
        print(f"not written: {', '.join(map(str, paths))} ({why})", file=sys.stderr)
    _say(args, f"manifest: {out_dir / 'manifest.json'}")
    if outcome.error:
        print(f"error: {outcome.error}", file=sys.stderr)
    return outcome.exit_code


def _clip_input(graph_path: Path, given: str | None, inputs: dict[str, str]) -> str:
    spec_inputs = load_spec(graph_path, inputs, require_inputs=False).inputs
    if given is not None:
        if given not in spec_inputs:
            hint = suggest(given, spec_inputs)
            raise UsageError(f"{graph_path} has no input '{given}'" + (f" ({hint})" if hint else ""))
        return given
    required = [name for name, i in spec_inputs.items() if i.required and name not in inputs]
    if len(required) != 1:
        raise UsageError(f"{graph_path}: say which input takes the clip with --clip-input "
                         f"(required inputs: {', '.join(required) or 'none'})")
    return required[0]


def _run_tasks(tasks: list[Task], args: argparse.Namespace, out_root: Path, desc: str) -> list[dict]:
    executor = make_executor(args.executor, args.workers, args.scheduler)
    try:
        results = run_tasks(tasks, executor, args.force, False if args.no_progress else None, desc,
                            stop_file=out_root / ".stop")
    finally:
        executor.close()
    write_summary(results, out_root / "batch.json", executor.name)
    return results


def _print_results(results: list[dict]) -> None:
    for r in results:
        label = " / ".join(str(r[k]) for k in ("variant", "clip") if r.get(k) is not None)
        error = f"\n           {r['error']}" if r.get("error") else ""
        retries = f" (after {r['retries']} worker deaths)" if r.get("retries") else ""
        print(f"{r['status']:>9}  {label}  -> {r['out_dir']}{retries}{error}")


def _cmd_batch(args: argparse.Namespace) -> int:
    _graph_file(args)
    inputs = _pairs(args.input, "-i")
    name = _clip_input(args.graph, args.clip_input, inputs)
    values: list[str] = []
    for clip in args.clips:
        try:
            values.extend(expand_over(f"{name}={clip}")[1])
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
    out_root = args.out or Path("runs") / args.graph.stem
    mode = args.mode or "stream"
    cache_dir = None if args.no_cache else str(args.cache_dir or default_cache_dir())
    tasks = [Task(str(args.graph), inputs | {name: value}, tuple(args.set), str(out_root / clip_name), mode,
                  cache_dir, False, {"clip": clip_name})
             for clip_name, value in zip(clip_names(values), values, strict=True)]
    results = _run_tasks(tasks, args, out_root, "clips")
    _print_results(results)
    ok = sum(r["status"] in ("ok", "done") for r in results)
    done = sum(r["status"] == "done" for r in results)
    print(f"{ok} of {len(results)} clips succeeded ({done} already done); "
          f"summary in {out_root / 'batch.json'}")
    return exit_code(results)


def _cmd_ablate(args: argparse.Namespace) -> int:
    sweep = load_sweep(args.sweep)
    if args.mode:
        sweep = replace(sweep, spec=sweep.spec.model_copy(update={"mode": args.mode}))
    out_root = args.out or Path("runs") / "ablate" / sweep.spec.sweep
    cache_dir = None if args.no_cache else (args.cache_dir or default_cache_dir())
    for name, why in sweep.skipped.items():
        print(f"clip '{name}' skipped: {why}")
    results = _run_tasks(sweep.tasks(out_root, cache_dir), args, out_root, sweep.spec.sweep)
    _print_results([r for r in results if r["status"] not in ("ok", "done")])
    for path in write_report(out_root, sweep, results):
        print(f"wrote {path}")
    ok = sum(r["status"] in ("ok", "done") for r in results)
    print(f"{ok} of {len(results)} runs succeeded")
    return exit_code(results)


def _cmd_validate(args: argparse.Namespace) -> int:
    _graph_file(args)
    checked = check_file(args.graph, _pairs(args.input, "-i"), args.set, args.allow_any_include)
    print(f"{args.graph}: {checked.lines[0]}")
    for line in checked.lines[1:]:
        print(f"  {line}")
    return EXIT_OK


def _cmd_nodes(args: argparse.Namespace) -> int:
    infos = describe_all(REGISTRY)
    if args.types:
        known = {i["type"]: i for i in infos}
        missing = [t for t in args.types if t not in known]
        if missing:
            hint = suggest(missing[0], known)
            raise UsageError(f"unknown node type '{missing[0]}'" + (f" ({hint})" if hint else ""))
        infos = [known[t] for t in args.types]
    if args.format == "json":
        _emit(json.dumps(infos, indent=2, default=repr) + "\n", args.out)
    elif args.format == "markdown":
        _emit(describe_markdown(infos), args.out)
    else:
        _emit("\n\n".join(describe_text(i) for i in infos) + "\n", args.out)
    return EXIT_OK


def _cmd_graph(args: argparse.Namespace) -> int:
    _graph_file(args)
    graph = load_graph(args.graph, _pairs(args.input, "-i"), args.set, require_inputs=False,
                       allow_any_include=args.allow_any_include)
    if args.format == "png":
        if args.out is None:
            raise UsageError("--format png needs -o FILE.png")
        to_png(graph, str(args.out))
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        _emit(to_dot(graph) if args.format == "dot" else to_mermaid(graph), args.out)
    return EXIT_OK


def _cmd_schema(args: argparse.Namespace) -> int:
    _emit(json.dumps(graph_schema(REGISTRY), indent=2, default=repr) + "\n", args.out)
    return EXIT_OK


def _cmd_cache(args: argparse.Namespace) -> int:
    cache = Cache(args.cache_dir)
    entries, size = cache.clear() if args.action == "clear" else cache.info()
    what = "removed" if args.action == "clear" else "holds"
    print(f"batch cache {cache.root}: {what} {entries} entr{'y' if entries == 1 else 'ies'}, "
          f"{size / 2**20:.1f} MiB")
    return EXIT_OK


COMMANDS = {"run": _cmd_run, "batch": _cmd_batch, "ablate": _cmd_ablate, "validate": _cmd_validate,
            "nodes": _cmd_nodes, "graph": _cmd_graph, "schema": _cmd_schema, "cache": _cmd_cache}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``nodeflow`` console script; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        handler = getattr(args, "handler", None) or COMMANDS[args.command]
        return handler(args)
    except NodeflowError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if is_message(exc):
            print(f"error: {exc}", file=sys.stderr)
            return getattr(exc, "exit_code", EXIT_RUNTIME)
        if args.debug:
            raise
        print(f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_RUNTIME


if __name__ == "__main__":
    sys.exit(main())
