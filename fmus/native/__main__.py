"""``python -m fmus.native [--out DIR] [--controller NAME ...] [--if-stale]``: build native controller FMUs."""
from __future__ import annotations

import argparse
import sys

from .package import DEFAULT_OUT, build_native_all, build_native_fmu, is_up_to_date, native_paths


def main(argv: list[str] | None = None) -> int:
    """Build the native FMUs and print their paths."""
    parser = argparse.ArgumentParser(prog="python -m fmus.native", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default build/native)")
    parser.add_argument("--cache-dir", default="build/synthesis", help="synthesis cache folder")
    parser.add_argument("--controller", action="append", help="only this controller (repeatable; no cross-check files)")
    parser.add_argument("--if-stale", action="store_true", help="build only if the folder is missing or out of date")
    args = parser.parse_args(argv)
    if args.controller:
        paths = [build_native_fmu(c, args.out, cache_dir=args.cache_dir) for c in args.controller]
    elif args.if_stale and is_up_to_date(args.out):
        paths = native_paths(args.out)
    else:
        paths = build_native_all(args.out, cache_dir=args.cache_dir)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
