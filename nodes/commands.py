"""``nodeflow asm train`` and ``nodeflow asm eval``: the Active Shape Model's commands.

Registered through the ``nodeflow.commands`` entry point.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from nodeflow_capture.asm.dataset import find_faces, split
from nodeflow_capture.asm.evaluate import THRESHOLD, evaluate_faces, summarise, write_report
from nodeflow_capture.asm.model_file import DEFAULT_MODEL, ASMModel, SearchSettings
from nodeflow_capture.asm.train import train_asm
from nodeflow_capture.shared_data import shared_data_dir

from nodeflow.errors import EXIT_INVALID, EXIT_OK, UserError
from nodeflow.threads import limit_threads


def _default_faces() -> Path | None:
    root = shared_data_dir()
    return None if root is None else root / "faces68" / "train"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``asm train`` and ``asm eval`` to the ``nodeflow`` command line."""
    asm = sub.add_parser("asm", help="train and evaluate the Active Shape Model")
    verbs = asm.add_subparsers(dest="asm_command", required=True, metavar="VERB")
    default = _default_faces()
    train = verbs.add_parser("train", help="train a model from images with iBUG .pts files")
    train.add_argument("--data", type=Path, default=default, help=f"face folder (default {default})")
    train.add_argument("--out", type=Path, required=True,
                       help="model file to write (use it with --model, or a node's params.model)")
    train.add_argument("--variance", type=float, default=0.98, help="shape variance the modes keep")
    train.add_argument("--max-faces", type=int, default=None, help="train on the first N faces only")
    train.add_argument("--no-progress", action="store_true")
    train.set_defaults(handler=_train)
    ev = verbs.add_parser("eval", help="NME, error curve, failure and detection rates on held-out faces")
    ev.add_argument("--data", type=Path, default=default, help=f"face folder (default {default})")
    ev.add_argument("--model", type=Path, default=None, help="model file (default: the shipped model)")
    ev.add_argument("--split", choices=("validation", "all"), default="validation",
                    help="the model's held-out faces (default) or every face in --data")
    ev.add_argument("--search", choices=("regression", "profiles", "regression+profiles"), default=None,
                    help="search (default: the model's)")
    ev.add_argument("--profile", choices=("2d", "1d"), default=None, help="profiles (default: the model's)")
    ev.add_argument("--limit", type=int, default=None, help="evaluate the first N faces only")
    ev.add_argument("-o", "--out", type=Path, default=Path("runs/asm_eval"), help="report folder")
    ev.add_argument("--no-progress", action="store_true")
    ev.set_defaults(handler=_eval)


def _need_data(path: Path | None) -> Path:
    if path is None:
        raise UserError("no face data: pass --data DIR (or set NODEFLOW_DATA)")
    return path


def _train(args: argparse.Namespace) -> int:
    if args.out.resolve() == DEFAULT_MODEL.resolve():
        raise UserError(f"--out {args.out} is the shipped model; write a new model elsewhere and use it "
                        "with --model (or a node's params.model)")
    data = _need_data(args.data)
    with limit_threads(1):
        model = train_asm(data, SearchSettings(), args.variance, max_faces=args.max_faces,
                          progress=not args.no_progress)
    model.save(args.out)
    m = model.meta
    print(f"trained on {m['training_faces']} faces ({m['training_shapes']} shapes with mirror images), "
          f"{m['modes']} shape modes, {len(m['validation_faces'])} faces held out, {m['seconds']} s")
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e6:.1f} MB)")
    return EXIT_OK


def _eval(args: argparse.Namespace) -> int:
    data = _need_data(args.data)
    model = ASMModel.load(args.model)
    changes = {k: v for k, v in (("search", args.search), ("profile", args.profile)) if v is not None}
    if changes:
        model = dataclasses.replace(model, settings=dataclasses.replace(model.settings, **changes))
    faces = find_faces(data)
    if args.split == "validation":
        held_out = set(model.meta.get("validation_faces", []))
        faces = [f for f in faces if f.name in held_out] if held_out else split(faces)[1]
    if args.limit:
        faces = faces[: args.limit]
    if not faces:
        print(f"error: none of the model's validation faces are in {data}", file=sys.stderr)
        return EXIT_INVALID
    with limit_threads(1):
        results = evaluate_faces(model, faces, progress=not args.no_progress)
    summary = summarise(results)
    written = write_report(results, summary, args.out)
    print(format_summary(summary))
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def format_summary(summary: dict) -> str:
    """A plain-text table of an evaluation summary."""
    lines = [f"faces {summary['faces']}, detected {summary['detected']} "
             f"(detection rate {summary['detection_rate']:.1%})"]
    if "fit" not in summary:
        return lines[0]
    lines.append(f"{'':28}{'ASM fit':>10}{'start':>10}")
    fit, start = summary["fit"], summary["start"]
    for key, label in (("mean_nme", "mean NME"), ("median_nme", "median NME"), ("p95_nme", "p95 NME"),
                       (f"auc@{THRESHOLD}", f"AUC@{THRESHOLD}"),
                       (f"failure_rate@{THRESHOLD}", f"failure rate @{THRESHOLD}"),
                       ("failure_rate_counting_missed_faces", "  counting missed faces")):
        lines.append(f"{label:28}{fit[key]:>10.4f}{start[key]:>10.4f}")
    for group in fit["groups"]:
        label = "NME " + group
        lines.append(f"{label:28}{fit['groups'][group]:>10.4f}{start['groups'][group]:>10.4f}")
    detect = summary["detect_ms"]
    lines.append(f"detection ms median {detect['median']:.1f}, p95 {detect['p95']:.1f}; "
                 f"fit ms median {summary['fit_ms']['median']:.1f}, p95 {summary['fit_ms']['p95']:.1f}")
    return "\n".join(lines)
