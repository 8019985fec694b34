"""``python -m fmus.native [--out DIR] [--controller NAME ...] [--if-stale] [--fmi-version 2|3|both]``: build native
controller FMUs."""
from __future__ import annotations

import argparse
import sys

from .package import build_native_all, build_native_fmu, default_out, is_up_to_date, native_paths


def main(argv: list[str] | None = None) -> int:
    """Build the native FMUs and print their paths."""
    parser = argparse.ArgumentParser(prog="python -m fmus.native", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None,
                        help="output folder (default build/native; FMI 3.0: build/native3; with 'both': the FMI 3.0 "
                             "twins go to OUT/fmi3)")
    parser.add_argument("--cache-dir", default="build/synthesis", help="synthesis cache folder")
    parser.add_argument("--controller", action="append", help="only this controller (repeatable; no cross-check files)")
    parser.add_argument("--if-stale", action="store_true", help="build only if the folder is missing or out of date")
    parser.add_argument("--fmi-version", choices=["2", "3", "both"], default="2",
                        help="FMI 2.0 (default), the FMI 3.0 twins, or both")
    args = parser.parse_args(argv)
    versions = (2, 3) if args.fmi_version == "both" else (int(args.fmi_version),)
    paths = []
    for version in versions:
        if args.out is None:
            out = default_out(version)
        else:
            out = f"{args.out}/fmi3" if args.fmi_version == "both" and version == 3 else args.out
        if args.controller:
            paths += [build_native_fmu(c, out, cache_dir=args.cache_dir, fmi_version=version) for c in args.controller]
        elif args.if_stale and is_up_to_date(out, version):
            paths += native_paths(out)
        else:
            paths += build_native_all(out, cache_dir=args.cache_dir, fmi_version=version)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
