"""``python -m fmus.native [--out DIR] [--controller NAME ...] [--plant] [--road-scenario NAME|FILE ...]
[--param KEY=VALUE ...] [--if-stale] [--fmi-version 2|3|both]``: build native FMUs.

Without options: every native controller FMU and the native ``Vehicle.fmu`` and ``Road.fmu`` (every built-in
scenario).  ``--controller``: only those controllers.  ``--plant``: only ``Vehicle.fmu`` and ``Road.fmu``.
``--road-scenario``: ``Vehicle.fmu`` and a ``Road.fmu`` for these scenarios (built-in names or scenario files;
repeatable), e.g. ``python -m fmus.native --road-scenario path/to/pothole.toml --out DIR``.  ``--param``: start
values of the vehicle parameters of the plant FMUs (the road grids are computed for its ``contact_length``).
``--fmi-version``: FMI 2.0 (default), the FMI 3.0 twins, or both (FMI 3.0 into ``DIR/fmi3``).
"""
from __future__ import annotations

import argparse
import sys

from .package import build_native_all, build_native_fmu, default_out, is_up_to_date, native_paths


def _overrides(items: list[str] | None) -> dict[str, str]:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"python -m fmus.native: error: --param {item!r}: expected KEY=VALUE")
        out[key] = value
    return out


def main(argv: list[str] | None = None) -> int:
    """Build the native FMUs and print their paths."""
    parser = argparse.ArgumentParser(prog="python -m fmus.native", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None,
                        help="output folder (default build/native; FMI 3.0: build/native3; with 'both': the FMI 3.0 "
                             "twins go to OUT/fmi3)")
    parser.add_argument("--cache-dir", default="build/synthesis", help="synthesis cache folder")
    parser.add_argument("--controller", action="append", help="only this controller (repeatable; no cross-check files)")
    parser.add_argument("--plant", action="store_true", help="only the native Vehicle.fmu and Road.fmu")
    parser.add_argument("--road-scenario", action="append", metavar="NAME|FILE",
                        help="the native Road.fmu for this scenario (built-in name or .toml file; repeatable), "
                             "with Vehicle.fmu")
    parser.add_argument("--param", action="append", metavar="KEY=VALUE",
                        help="start value of a vehicle parameter of the plant FMUs (repeatable)")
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
        elif args.plant or args.road_scenario or args.param:
            from plant.params import ParameterError, load_params
            from plant.scenario import ScenarioError

            from .plant_package import build_native_plant

            try:
                params = load_params(overrides=_overrides(args.param))
                paths += build_native_plant(out, args.road_scenario, params=params, fmi_version=version)
            except (ParameterError, ScenarioError, OSError, ValueError) as exc:
                print(f"python -m fmus.native: error: {exc}", file=sys.stderr)
                return 2
        elif args.if_stale and is_up_to_date(out, version):
            paths += native_paths(out)
        else:
            paths += build_native_all(out, cache_dir=args.cache_dir, fmi_version=version)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
