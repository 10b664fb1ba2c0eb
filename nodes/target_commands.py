"""``nodeflow target preview``: draw a retargeting target with its landmarks numbered.

Checks a user target before a run: an image with its landmarks file, or a
mesh with its landmark map (the 44 capture points, numbered in markup order),
or the generated defaults. Registered through the ``nodeflow.commands`` entry point.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.preview import preview_2d, preview_3d
from nodeflow_capture.retarget.targets import load_target2d, load_target3d

from nodeflow.errors import EXIT_OK, UserError


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``target preview`` to the ``nodeflow`` command line."""
    target = sub.add_parser("target", help="inspect retargeting targets")
    verbs = target.add_subparsers(dest="target_command", required=True, metavar="VERB")
    preview = verbs.add_parser("preview", help="draw a target with its landmarks numbered (PNG)")
    kind = preview.add_mutually_exclusive_group()
    kind.add_argument("--image", help="2D target image (default: the generated cartoon)")
    kind.add_argument("--mesh", help="3D target mesh (OBJ/PLY/glTF)")
    kind.add_argument("--head", action="store_true", help="the generated 3D stylised head")
    preview.add_argument("--landmarks", help="landmarks file (image) or landmark map (mesh)")
    preview.add_argument("--markup", default="capture44", help="markup of the capture (default capture44)")
    preview.add_argument("-o", "--out", type=Path, default=Path("target_preview.png"), help="PNG to write")
    preview.set_defaults(handler=_preview)


def _preview(args: argparse.Namespace) -> int:
    markup = load_markup(args.markup)
    if args.mesh or args.head:
        image = preview_3d(load_target3d(markup, args.mesh, args.landmarks))
    else:
        image = preview_2d(load_target2d(markup, args.image, args.landmarks))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), image):
        raise UserError(f"cannot write {args.out}")
    print(f"wrote {args.out}")
    return EXIT_OK
