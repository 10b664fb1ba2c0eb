"""The ``nodeflow`` command: run, validate, nodes, graph, schema, and commands added by plugins.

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
from pathlib import Path

from nodeflow import __version__
from nodeflow.cache import Cache, default_cache_dir
from nodeflow.describe import describe_all, describe_text
from nodeflow.draw import to_dot, to_mermaid, to_png
from nodeflow.errors import (
    EXIT_INTERRUPTED,
    EXIT_INVALID,
    EXIT_OK,
    EXIT_RUNTIME,
    NodeflowError,
    suggest,
)
from nodeflow.graph import load_graph
from nodeflow.registry import REGISTRY
from nodeflow.runs import expand_over, run_graph, run_many
from nodeflow.schema import graph_schema

COMMAND_ENTRY_POINTS = "nodeflow.commands"


class UsageError(NodeflowError):
    exit_code = EXIT_INVALID


def _pairs(items: list[str], flag: str) -> dict[str, str]:
    values = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"{flag} wants NAME=VALUE, got '{item}'")
        values[name.strip()] = value
    return values


def _add_graph_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("graph", type=Path, help="graph file (YAML)")
    p.add_argument("-i", "--input", action="append", default=[], metavar="NAME=VALUE",
                   help="value of a graph input (repeatable)")
    p.add_argument("-s", "--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="override a parameter, or swap a node type with NODE.type=TYPE")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nodeflow", description=__doc__.split("\n\n")[0])
    parser.add_argument("--version", action="version", version=f"nodeflow {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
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
    run.add_argument("--cache-dir", type=Path, default=None,
                     help=f"batch cache folder (default {default_cache_dir()})")
    run.add_argument("--no-cache", action="store_true", help="batch mode without the cache")
    run.add_argument("--strict", action="store_true", help="type-check every packet")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--threads", type=int, default=1, metavar="N",
                     help="BLAS/OpenMP threads during the run (default 1; 0 = the libraries' default)")

    val = sub.add_parser("validate", help="check a graph and list every problem")
    _add_graph_args(val)

    nodes = sub.add_parser("nodes", help="list registered node types with ports and params")
    nodes.add_argument("types", nargs="*", help="only these types")
    nodes.add_argument("--format", choices=("text", "json"), default="text")

    draw = sub.add_parser("graph", help="draw a graph as DOT or Mermaid")
    _add_graph_args(draw)
    draw.add_argument("--format", choices=("dot", "mermaid", "png"), default="dot")
    draw.add_argument("-o", "--out", type=Path, help="write to this file instead of stdout")

    schema = sub.add_parser("schema", help="JSON Schema of graph files, for editors")
    schema.add_argument("-o", "--out", type=Path, help="write to this file instead of stdout")
    for entry in importlib.metadata.entry_points(group=COMMAND_ENTRY_POINTS):
        try:
            entry.load()(sub)
        except Exception as exc:
            warnings.warn(f"nodeflow command plugin '{entry.name}' ({entry.value}) failed to load: {exc}",
                          stacklevel=1)
    return parser


def _emit(text: str, out: Path | None) -> None:
    if out is None:
        sys.stdout.write(text)
    else:
        out.write_text(text)
        print(f"wrote {out}", file=sys.stderr)


def _cmd_run(args: argparse.Namespace) -> int:
    inputs = _pairs(args.input, "-i")
    cache = None if args.no_cache or args.mode != "batch" else Cache(args.cache_dir)
    progress = False if args.no_progress else None
    if args.over:
        try:
            name, values = expand_over(args.over)
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
        out_root = args.out or Path("runs") / args.graph.stem
        results, code = run_many(args.graph, name, values, out_root, inputs, args.set,
                                 args.mode, cache, progress)
        for r in results:
            line = f"{r.status:>11}  {r.name}  -> {r.out_dir}"
            print(line + (f"\n             {r.error}" if r.error else ""))
        ok = sum(r.status == "ok" for r in results)
        print(f"{ok} of {len(results)} clips succeeded; summary in {out_root / 'batch.json'}")
        return code
    graph = load_graph(args.graph, inputs, args.set, args.out)
    out_dir = args.out or Path("runs") / graph.spec.name
    if args.out is None:
        graph = load_graph(args.graph, inputs, args.set, out_dir)
    outcome = run_graph(graph, out_dir, args.mode, cache, progress, args.strict, args.profile,
                        args.threads or None)
    if args.profile and outcome.profiler is not None:
        print(outcome.profiler.table())
    if outcome.batch is not None:
        cached = [n for n, s in outcome.batch.status.items() if s == "cached"]
        print(f"{len(outcome.batch.status) - len(cached)} nodes ran, {len(cached)} from cache"
              + (f" ({', '.join(cached)})" if cached else ""))
    for line in outcome.report:
        print(line)
    for path in outcome.written:
        print(f"wrote {path}")
    print(f"manifest: {out_dir / 'manifest.json'}")
    if outcome.error:
        print(f"error: {outcome.error}", file=sys.stderr)
    return outcome.exit_code


def _cmd_validate(args: argparse.Namespace) -> int:
    graph = load_graph(args.graph, _pairs(args.input, "-i"), args.set)
    print(f"{args.graph}: ok ({len(graph.nodes)} nodes, {len(graph.edges)} edges, "
          f"{len(graph.sources)} source{'s' if len(graph.sources) != 1 else ''})")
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
        print(json.dumps(infos, indent=2, default=repr))
    else:
        print("\n\n".join(describe_text(i) for i in infos))
    return EXIT_OK


def _cmd_graph(args: argparse.Namespace) -> int:
    graph = load_graph(args.graph, _pairs(args.input, "-i"), args.set, require_inputs=False)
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


COMMANDS = {"run": _cmd_run, "validate": _cmd_validate, "nodes": _cmd_nodes,
            "graph": _cmd_graph, "schema": _cmd_schema}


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
        if args.debug:
            raise
        print(f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_RUNTIME


if __name__ == "__main__":
    sys.exit(main())
