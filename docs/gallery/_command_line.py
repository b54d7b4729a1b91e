"""The command line every gallery example shares: ``python docs/gallery/NAME.py OUT [--quick]``."""

from __future__ import annotations

import argparse


def run_from_command_line(main, doc: str, quick_help: str) -> None:
    """Parse ``OUT [--quick]`` (``doc``'s first line the description, ``quick_help`` what
    ``--quick`` does) and call ``main(OUT, quick=...)``."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("out", help="output directory")
    p.add_argument("--quick", action="store_true", help=quick_help)
    args = p.parse_args()
    main(args.out, quick=args.quick)
