"""The ``cosim`` command line: list, build, run, export-ssp, compare, sweep, tune, metrics, synthesize, validate.

Subcommands mirror the functions they call (FMPy habit).  Bad input — unknown names, bad values, missing
files — prints one line ``cosim: error: ...`` and exits with 2, never a traceback.  A simulation that stops on
an FMU error prints one line naming the FMU, the call and the time, keeps what was recorded (marked
partial) and exits with 1.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Sequence

DEFAULT_FMU_DIR = Path("build") / "fmus"  # pythonfmu FMUs (cosim.study.fmu_sources)
DEFAULT_NATIVE_DIR = Path("build") / "native"  # native (C, Python-free) FMUs
DEFAULT_CACHE_DIR = Path("build") / "synthesis"


class UsageError(Exception):
    """Bad input from the command line; printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors: one line, exit 2
        raise UsageError(message)


# ---------------------------------------------------------------------------------------------------
def _progress_bar(total: float, label: str):
    """A tqdm bar on stderr that appears only for runs longer than ~2 s; returns (callback, close)."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None, lambda: None
    bar = tqdm(total=round(total, 6), desc=label, unit="s", delay=2.0, leave=False, file=sys.stderr,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s sim [{elapsed}<{remaining}]")
    state = {"last": 0.0}

    def update(t: float, stop: float | None = None) -> None:
        if t - state["last"] >= 0.05 or t >= total:
            bar.update(t - state["last"])
            state["last"] = t

    return update, bar.close


def _parse_params(pairs: Sequence[str]) -> dict[str, str]:
    params: dict[str, str] = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--param expects KEY=VALUE, got '{pair}'")
        params[key.strip()] = value
    return params


# ---------------------------------------------------------------------------------------------------
def cmd_list(args: argparse.Namespace) -> int:
    from controllers.catalogue import CONTROLLERS
    from plant.scenario import load_scenario
    from plant.scenarios import builtin_scenarios

    print("scenarios:")
    for name, path in builtin_scenarios().items():
        s = load_scenario(path)
        first = s.description.splitlines()[0] if s.description else ""
        print(f"  {name:<14} {s.speed_kmh:5.0f} km/h {s.duration_s:5.1f} s  {first}")
    print("controllers:")
    for name, entry in CONTROLLERS.items():
        print(f"  {name:<14} {entry.description}")
    return 0


def cmd_build(args: argparse.Namespace) -> int:
    from .study.fmu_sources import build

    if args.fmi_version != "2" and not args.native:
        raise UsageError("--fmi-version applies to --native (the pythonfmu FMUs are FMI 2.0)")
    out = Path(args.out) if args.out else None  # default by kind and FMI version (cosim.study.fmu_sources)
    paths = build(out, native=args.native, cache_dir=Path(args.cache_dir), fmi_version=args.fmi_version)
    for path in paths:
        print(path)
    return 0


def _prepare_fmus(args: argparse.Namespace, controllers: Sequence[str]) -> tuple[Path, str]:
    """The folder and kind of the command's FMUs, built once per command (cosim.study.fmu_sources.prepare)."""
    from .study.fmu_sources import prepare

    requested = "native" if getattr(args, "native", False) else getattr(args, "fmu_kind", "auto")
    folder = Path(args.fmu_dir) if args.fmu_dir is not None else None
    return prepare(requested, folder, controllers, Path(getattr(args, "cache_dir", DEFAULT_CACHE_DIR)),
                   fmi_version=int(getattr(args, "fmi_version", "2")))


def _spec(args: argparse.Namespace, source, controller: str, fmus: tuple[Path, str]):
    """The run specification of one (scenario, controller) pair of the command line, checked once."""
    from controllers.catalogue import SAMPLE_TIME_S

    from .study.fmu_sources import car_fmus
    from .study.spec import make_run_spec

    params = _parse_params(args.param)
    folder, kind = fmus
    files = car_fmus(source, controller, kind=kind, folder=folder, params=params)
    step = args.step_size if args.step_size is not None else SAMPLE_TIME_S
    return make_run_spec(source, controller, files, step_size=step, stop_time=args.stop_time, params=params,
                         algorithm=getattr(args, "algorithm", "gauss-seidel"),
                         max_steps=args.max_steps)


def _run(spec, out_dir: Path | None, label: str, stop, extracted=None):
    """Run one specification with a progress bar that also honours a requested stop (Ctrl-C, SIGTERM);
    ``extracted`` (:class:`cosim.master.extraction.ExtractedFmus`) reuses FMUs extracted for earlier runs."""
    from .study.experiment import run

    update, close = _progress_bar(spec.stop_time, label)
    unpacked = None if extracted is None else extracted.folders(
        [spec.fmus.road, spec.fmus.vehicle, spec.fmus.controller])
    try:
        return run(spec, out_dir=out_dir, progress=stop.guard(update), unpacked=unpacked)
    finally:
        close()


def _stopped(stop, where: Path) -> int:
    """The one line and the exit status of a command stopped by a signal."""
    print(f"cosim: {stop.description}: stopped; partial results kept in {where}", file=sys.stderr)
    return stop.exit_code


def cmd_run(args: argparse.Namespace) -> int:
    from .study.outputs import prepare_output_folder
    from .study.spec import controller_names, load_scenario_source
    from .study.stopping import StopSignals

    if args.ssp is not None:
        if args.scenario is not None or args.controller is not None:
            raise UsageError("give either --ssp or --scenario and --controller, not both")
        return cmd_run_ssp(args)
    if args.scenario is None or args.controller is None:
        raise UsageError("give --scenario and --controller (or --ssp FILE.ssp)")
    source = load_scenario_source(args.scenario)
    controller_names([args.controller])
    out = prepare_output_folder(Path(args.out))  # before any build or simulation
    fmus = _prepare_fmus(args, [args.controller])
    spec = _spec(args, source, args.controller, fmus)
    label = f"{source.name}/{args.controller} ({fmus[1]}" + (", FMI 3.0)" if fmus[1] == "native" and
                                                            args.fmi_version == "3" else ")")
    with StopSignals() as stop:
        record = _run(spec, out, label, stop)
    if stop.requested:
        return _stopped(stop, out)
    m = record.metrics
    print(f"{source.name} / {args.controller}: roll {m['rms']['roll_deg']:.4g} deg rms, "
          f"W_k vertical {m['iso2631']['vertical_acc_wk_m_s2']:.4g} m/s2, "
          f"{m['run']['real_time_factor']:.1f}x real time -> {args.out}")
    if record.error:
        print(f"cosim: error: {record.error} (partial results written to {args.out})", file=sys.stderr)
        return 1
    return 0


def cmd_run_ssp(args: argparse.Namespace) -> int:
    """Run the system of an SSP archive with the master; write result.csv with component.variable columns."""
    import shutil
    import tempfile

    from controllers.catalogue import SAMPLE_TIME_S

    from .master.execution import simulate_system
    from .master.results import write_csv
    from .master.ssp import load_ssp
    from .study.outputs import clear_run_files, prepare_output_folder
    from .study.spec import check_time_grid
    from .study.stopping import StopSignals

    if args.param:
        raise UsageError("--param does not apply to --ssp runs (the archive's parameter bindings are used)")
    path = Path(args.ssp)
    if not path.is_file():
        raise UsageError(f"no such file: {path}")
    out = prepare_output_folder(Path(args.out))
    unpack = tempfile.mkdtemp(prefix="cosim_ssp_")
    try:
        with StopSignals() as signals:
            system, step, stop = load_ssp(path, unpack_dir=unpack)
            step = args.step_size if args.step_size is not None else (step if step is not None else SAMPLE_TIME_S)
            stop = args.stop_time if args.stop_time is not None else stop
            if stop is None:
                raise UsageError(f"{path} has no DefaultExperiment stopTime; give --stop-time")
            check_time_grid(step, stop, max_steps=args.max_steps, where=f"{path}: ")
            update, close = _progress_bar(stop, path.name)
            try:
                run = simulate_system(system, stop_time=stop, step_size=step, algorithm=args.algorithm,
                                      names="prefixed", progress=signals.guard(update), max_steps=args.max_steps)
            finally:
                close()
    finally:
        shutil.rmtree(unpack, ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)
    clear_run_files(out)
    if run.samples is not None:
        write_csv(out / "result.csv", run.samples, partial=run.partial, error=run.error)
    print(f"{path.name}: {len(system.components)} components, {len(system.connections)} connections, "
          f"{run.simulated_time_s:g} s in steps of {step:g} s -> {out / 'result.csv'}")
    if signals.requested:
        return _stopped(signals, out)
    if run.error:
        print(f"cosim: error: {run.error} (partial results written to {out})", file=sys.stderr)
        return 1
    return 0


def cmd_export_ssp(args: argparse.Namespace) -> int:
    """Write the car system of a scenario and controller as an SSP 1.0 archive."""
    from .master.ssp import export_ssp
    from .study.outputs import prepare_output_file
    from .study.spec import controller_names, load_scenario_source

    prepare_output_file(Path(args.out), "OUT.ssp")
    source = load_scenario_source(args.scenario)
    controller_names([args.controller])
    spec = _spec(args, source, args.controller, _prepare_fmus(args, [args.controller]))
    out = export_ssp(spec.system(), Path(args.out), step_size=spec.step_size, stop_time=spec.stop_time,
                     name=f"{source.name}-{args.controller}")
    print(out)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    import tempfile

    from .master.extraction import ExtractedFmus
    from .master.results import to_json, write_json
    from .study.designs import design_note, design_summaries
    from .study.outputs import prepare_output_folder, run_folder
    from .study.record import RunRecord
    from .study.report import comparison_json, write_comparison_report
    from .study.report.readme import table_from_comparison
    from .study.spec import controller_names, load_scenario_source
    from .study.stopping import StopSignals

    sources = [load_scenario_source(s) for s in (args.scenario or _builtin_names())]
    controllers = controller_names(args.controller)
    out = prepare_output_folder(Path(args.out))  # before any build or simulation
    fmus = _prepare_fmus(args, controllers)
    specs = [_spec(args, source, controller, fmus) for source in sources for controller in controllers]
    folders = [run_folder(out, spec.scenario_name, spec.controller.name) for spec in specs]
    if len(set(folders)) < len(folders):
        raise UsageError("two scenarios have the same name (their run folders would clash)")
    records: list[RunRecord] = []
    failed: list[str] = []
    with StopSignals() as stop, tempfile.TemporaryDirectory(prefix="cosim_compare_") as tmp:
        extracted = ExtractedFmus(tmp)  # each FMU file unzipped once for every pair that uses it
        for spec, folder in zip(specs, folders):
            name = f"{spec.scenario_name}/{spec.controller.name}"
            record = _run(spec, folder, name, stop, extracted)
            records.append(record)
            if stop.requested:
                break
            status = "PARTIAL: " + record.error if record.error else "ok"
            wall = record.metrics["run"]["wall_time_s"]
            print(f"{spec.scenario_name:<12} {spec.controller.name:<10} {wall:6.1f} s wall  {status}")
            if record.error:
                failed.append(f"{name}: {record.error}")
    if stop.requested:  # the runs so far are on disk; no comparison of an unfinished set
        return _stopped(stop, out)
    out.mkdir(parents=True, exist_ok=True)
    designs = design_summaries(controllers, DEFAULT_CACHE_DIR)
    summary = comparison_json(records)
    summary["designs"] = designs
    write_json(out / "comparison.json", summary)
    (out / "readme_table.md").write_text(table_from_comparison(to_json(summary)))
    notes = [f"Run failed (partial): {f}" for f in failed] + [design_note(n, d) for n, d in designs.items()]
    report = write_comparison_report(records, out, notes=notes)
    print(f"report: {report}")
    if failed:
        print(f"cosim: error: {len(failed)} run(s) stopped early; first: {failed[0]}", file=sys.stderr)
        return 1
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a grid / Latin-hypercube sweep on Dask (``cosim.study.sweep.command``)."""
    from .study.sweep.command import run_sweep

    return run_sweep(args)


def cmd_tune(args: argparse.Namespace) -> int:
    """Tune a MIMO controller's weight set by closed-loop simulation (``cosim.study.tune``)."""
    from .study.tune import run_tune

    return run_tune(args)


def _builtin_names() -> list[str]:
    from plant.scenarios import builtin_scenarios

    return list(builtin_scenarios())


def cmd_metrics(args: argparse.Namespace) -> int:
    import numpy as np

    from plant.params import load_params

    from .master.results import read_csv, to_json
    from .study import metrics as m

    path = Path(args.file)
    if not path.is_file():
        raise UsageError(f"no such file: {path}")
    try:
        result = read_csv(path, required=m.required_columns())
    except (ValueError, UnicodeDecodeError) as exc:
        raise UsageError(str(exc) if str(path) in str(exc) else f"{path}: {exc}") from None
    bad = [n for n in result.dtype.names if not np.all(np.isfinite(result[n]))]
    if bad:
        count = int(sum(np.count_nonzero(~np.isfinite(result[n])) for n in bad))
        raise UsageError(f"{path}: {count} NaN or infinite value(s) in {', '.join(bad[:5])}"
                         f"{' ...' if len(bad) > 5 else ''}: the metrics of such a record are undefined")
    p = load_params()
    t = result["time"]
    lateral = None  # a built-in or file scenario gives the handling block its manoeuvre timing
    if args.scenario != "unknown":
        from .study.spec import load_scenario_source
        lateral = load_scenario_source(args.scenario).scenario.lateral
    try:
        out = m.compute_metrics(result, scenario=args.scenario, controller=args.controller,
                                step_size_s=float(t[1] - t[0]) if len(t) > 1 else math.nan,
                                stop_time_s=float(t[-1]), c_min=p.damper_c_min, c_max=p.damper_c_max,
                                arb_force_limit=p.arb_force_max if args.active_arb else math.inf,
                                arb_rate_limit=p.arb_force_rate_max if args.active_arb else math.inf,
                                wall_time_s=math.nan, partial=False, lateral=lateral)
    except ValueError as exc:
        raise UsageError(str(exc) if str(path) in str(exc) else f"{path}: {exc}") from None
    print(json.dumps(to_json(out), indent=2))
    return 0


def cmd_synthesize(args: argparse.Namespace) -> int:
    """Synthesise (or load from the cache) each designed controller and print its summary."""
    import time

    from controllers.catalogue import designed
    from controllers.registry import design_module, robust_stability_grid, synthesize
    from plant.params import load_params

    names = args.controller or designed()
    for n in names:
        if n not in designed():
            raise UsageError(f"unknown designed controller '{n}' (known: {', '.join(designed())})")
    p = load_params()
    report = {}
    for name in names:
        started = time.perf_counter()
        artifact, path, cached = synthesize(name, p, Path(args.cache_dir))
        elapsed = time.perf_counter() - started
        summary = design_module(name).summary(artifact)
        grid = robust_stability_grid(name, artifact, p)
        summary["robust_stability"] = {
            "grid": "sprung mass, Ixx, Iyy each -20 %, 0, +20 %",
            "points": len(grid), "stable_points": sum(r["stable"] for r in grid),
            "worst_pole": max(r["worst_pole"] for r in grid)}
        summary["artifact"] = str(path)
        summary["from_cache"] = cached
        summary["wall_time_s"] = elapsed
        report[name] = summary
        print(f"{name}: {'cached' if cached else 'synthesised'} in {elapsed:.2f} s -> {path}")
        for key, value in summary.items():
            if key not in ("artifact", "from_cache", "wall_time_s"):
                print(f"  {key}: {value}")
    if args.json:
        from .master.results import write_json

        write_json(Path(args.json), report)
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    from .study.fmu_sources import default_folder

    folder = Path(args.fmu_dir) if args.fmu_dir is not None else default_folder(
        "native" if args.native else "pythonfmu", int(args.fmi_version))
    files = [Path(f) for f in args.fmus] or sorted(folder.glob("*.fmu"))
    if not files:
        build = ("cosim build --native" + (" --fmi-version 3" if args.fmi_version == "3" else "") if args.native
                 else "cosim build")
        raise UsageError(f"no FMUs given and none found in {folder} (run '{build}' first)")
    bad = 0
    for f in files:
        if not f.is_file():
            raise UsageError(f"no such FMU: {f}")
        try:
            problems = validate_fmu(str(f))
        except Exception as exc:  # a broken archive is a problem of that FMU, not a crash
            problems = [f"cannot be read: {exc}"]
        version = _fmi_version_of(f)
        verdict = "ok" if not problems else f"{len(problems)} problem(s)"
        print(f"{f}: {verdict}" + (f" (FMI {version})" if version else ""))
        for p in problems:
            print(f"  - {p}")
        bad += bool(problems)
    return 1 if bad else 0


def _fmi_version_of(fmu: Path) -> str | None:
    """The fmiVersion of an FMU's modelDescription, None if it cannot be read."""
    try:
        from fmpy import read_model_description

        return str(read_model_description(str(fmu), validate=False).fmiVersion)
    except Exception:  # noqa: BLE001 -- validation reports the problem
        return None


# ---------------------------------------------------------------------------------------------------
def make_parser() -> argparse.ArgumentParser:
    """The argument parser (subcommands mirror the functions they call)."""
    from .study.spec import MAX_STEPS
    parser = _Parser(prog="cosim", description="Semi-active damper + active ARB ride-comfort co-simulation")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("list", help="list scenarios and controllers")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("build", help="build all FMUs")
    p.add_argument("--out", default=None, help="output folder (default build/fmus; with --native build/native)")
    p.add_argument("--native", action="store_true",
                   help="build the native (C, Python-free) FMUs instead, with the system C compiler")
    p.add_argument("--fmi-version", choices=["2", "3", "both"], default="2",
                   help="with --native: FMI 2.0 (default, build/native), the FMI 3.0 twins (build/native3), or both "
                        "(with --out: the twins in OUT/fmi3)")
    p.add_argument("--cache-dir", default=str(DEFAULT_CACHE_DIR), help="synthesis cache (default build/synthesis)")
    p.set_defaults(func=cmd_build)

    def fmu_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--fmu-kind", choices=["auto", "native", "pythonfmu"], default="auto",
                       help="native (C) or pythonfmu FMUs; auto (default): native when a C compiler is there")
        p.add_argument("--native", action="store_true", help="the same as --fmu-kind native")
        p.add_argument("--fmi-version", choices=["2", "3"], default="2",
                       help="of the native FMUs: FMI 2.0 (default) or their FMI 3.0 twins (build/native3)")
        p.add_argument("--fmu-dir", default=None,
                       help="folder of the FMUs (built if missing or stale; default build/native, build/native3 or "
                            "build/fmus by kind; a folder of cosim build keeps its kind)")

    def run_options(p: argparse.ArgumentParser) -> None:
        fmu_options(p)
        p.add_argument("--step-size", type=_positive_float("--step-size"), default=1e-3, help="communication step [s]")
        p.add_argument("--stop-time", type=_positive_float("--stop-time"), default=None,
                       help="stop time [s] (default: scenario duration)")
        p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                       help="parameter override, e.g. mass=2400 or vehicle.k_t=250000 (repeatable)")
        p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], default="gauss-seidel")
        p.add_argument("--max-steps", type=int, default=MAX_STEPS,
                       help=f"refuse runs of more communication steps (default {MAX_STEPS:,})")
        p.add_argument("--out", required=True, help="output folder")

    p = sub.add_parser("run", help="run one scenario with one controller, or the system of an SSP archive")
    p.add_argument("--scenario", default=None, help="built-in name or path of a scenario .toml file")
    p.add_argument("--controller", default=None, help="controller name (see 'cosim list')")
    run_options(p)
    p.add_argument("--ssp", default=None, metavar="FILE.ssp",
                   help="run this SSP 1.0 system instead (step and stop time from the archive unless given); "
                        "writes OUT/result.csv with component.variable columns")
    p.set_defaults(func=cmd_run, step_size=None)

    p = sub.add_parser("export-ssp", help="write the car system of a scenario and controller as an SSP 1.0 archive")
    p.add_argument("--scenario", required=True, help="built-in name or path of a scenario .toml file")
    p.add_argument("--controller", required=True, help="controller name (see 'cosim list')")
    p.add_argument("out", metavar="OUT.ssp", help="the archive to write")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter override, as for 'cosim run' (repeatable)")
    fmu_options(p)
    p.add_argument("--step-size", type=_positive_float("--step-size"), default=1e-3,
                   help="communication step [s] stored in the archive")
    p.add_argument("--stop-time", type=_positive_float("--stop-time"), default=None,
                   help="stop time [s] of the default experiment (default: scenario duration)")
    p.add_argument("--max-steps", type=int, default=MAX_STEPS,
                   help=f"refuse archives of more communication steps (default {MAX_STEPS:,})")
    p.set_defaults(func=cmd_export_ssp)

    p = sub.add_parser("compare", help="run every scenario with every controller and write the report")
    p.add_argument("--scenario", action="append", help="scenario (repeatable; default: all built-ins)")
    p.add_argument("--controller", action="append", help="controller (repeatable; default: all)")
    run_options(p)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("sweep", help="grid and Latin-hypercube sweeps of scenarios x controllers on Dask, "
                                     "to OUT/sweep.parquet, sweep.csv and report.md")
    from .study.sweep.command import add_arguments as add_sweep_arguments

    add_sweep_arguments(p, _positive_float)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("tune", help="tune a MIMO controller's weight set for ISO 2631 comfort by closed-loop "
                                    "simulation (CMA-ES on Dask), to OUT/tuning.json, convergence.png, artifact")
    from .study.tune import add_arguments as add_tune_arguments

    add_tune_arguments(p)
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("metrics", help="metrics of a result CSV with the standard columns, as JSON")
    p.add_argument("file", help="result.csv")
    p.add_argument("--scenario", default="unknown")
    p.add_argument("--controller", default="unknown")
    p.add_argument("--active-arb", action="store_true",
                   help="check ARB commands and forces against the actuator limits (force and rate)")
    p.set_defaults(func=cmd_metrics)

    p = sub.add_parser("synthesize",
                       help="synthesise the designed controllers (cached) and print gamma, poles, margins, time")
    p.add_argument("--controller", action="append", help="controller (repeatable; default: all designed ones)")
    p.add_argument("--cache-dir", default=str(DEFAULT_CACHE_DIR), help="synthesis cache folder")
    p.add_argument("--json", default=None, help="also write the summaries to this JSON file")
    p.set_defaults(func=cmd_synthesize)

    p = sub.add_parser("validate", help="validate FMUs with fmpy (non-zero exit on any problem)")
    p.add_argument("fmus", nargs="*", help="FMU files (default: every FMU in --fmu-dir, or --native-dir with --native)")
    p.add_argument("--fmu-dir", default=None,
                   help="folder of the FMUs (default build/fmus, with --native build/native or build/native3)")
    p.add_argument("--native", action="store_true", help="validate the native FMUs (default folder build/native)")
    p.add_argument("--fmi-version", choices=["2", "3"], default="2",
                   help="with --native: the FMI 2.0 FMUs (default) or the FMI 3.0 twins (default folder build/native3)")
    p.set_defaults(func=cmd_validate)
    return parser


def _positive_float(option: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got '{text}'") from None
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"must be a positive number, got '{text}'")
        return value
    return parse


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cosim`` console script."""
    from plant.params import ParameterError
    from plant.scenario import ScenarioError

    from .master.errors import CosimError

    try:
        args = make_parser().parse_args(argv)
        return int(args.func(args))
    except (UsageError, CosimError, ScenarioError, ParameterError) as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of our output went away (cosim list | head): not an error to report
        from .console import stdout_to_devnull

        stdout_to_devnull()
        return 141  # 128 + SIGPIPE, as for a process the shell saw killed by the closed pipe
    except OSError as exc:  # writing results failed (full disk, permissions): what was written is kept
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"cosim: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # outside a run (a second Ctrl-C, or while building)
        print("cosim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    from .console import console

    console()
