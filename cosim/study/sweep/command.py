"""``cosim sweep``: the command-line front of a sweep (arguments, checks, the run loop, Ctrl-C and --resume).

Order of work, so that bad input writes nothing: parse and check every argument, the scenarios, the keys
and the design, and every run's key (:class:`~cosim.study.sweep.plan.SweepPlan`); compare with ``sweep.json``
on ``--resume``; reach the scheduler (``--scheduler``); only then create ``--out`` and write ``sweep.json``,
start the local cluster (its scratch space in ``OUT/.dask-scratch``) and run.  Finished rows stream into part
files (:mod:`~cosim.study.sweep.table`); at the end, or on Ctrl-C, they are merged into ``sweep.parquet`` and
``sweep.csv``; a completed sweep also gets ``report.md`` with its figures.

Exit codes: 0 every run ok; 1 some run failed or stopped early (its row says why), or was interrupted on its
worker; 2 bad input (one line ``cosim: error: ...``); 130 Ctrl-C (finished rows kept, ``--resume`` completes).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
from collections import Counter
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, Sequence

from cosim.master.errors import ConfigurationError

__all__ = ["add_arguments", "run_sweep"]


def add_arguments(p: argparse.ArgumentParser, positive_float: Callable[[str], Callable[[str], float]]) -> None:
    """The options of ``cosim sweep`` (``positive_float(option)`` makes a checked float type)."""
    p.add_argument("--scenario", nargs="+", action="extend", required=True, metavar="S",
                   help="built-in scenario names or scenario .toml files")
    p.add_argument("--controller", nargs="+", action="extend", required=True, metavar="C",
                   help="controllers (see 'cosim list')")
    p.add_argument("--param", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a grid axis (repeatable; the grid is the product): keys as for 'cosim run --param', "
                        "or road.seed")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI",
                   help="a range sampled by a Latin hypercube (repeatable; needs --samples)")
    p.add_argument("--samples", type=int, default=None, metavar="N", help="Latin-hypercube samples of the ranges")
    p.add_argument("--seed", type=int, default=0, metavar="K", help="seed of the Latin hypercube (default 0)")
    p.add_argument("--stop-time", type=positive_float("--stop-time"), default=None,
                   help="stop time [s] (default: each scenario's duration)")
    p.add_argument("--step-size", type=positive_float("--step-size"), default=None,
                   help="communication step [s] (default: the controllers' sample time)")
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], default="gauss-seidel")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="worker processes of a local Dask cluster (default: the machine's cores)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on an existing Dask cluster, e.g. tcp://HOST:8786 (see README)")
    p.add_argument("--resume", action="store_true",
                   help="complete the sweep in --out (same arguments), without redoing finished runs")
    p.add_argument("--fmu-kind", choices=["auto", "native", "pythonfmu"], default="auto",
                   help="native (C) or pythonfmu FMUs; auto (default): native when a C compiler is there")
    p.add_argument("--native", action="store_true", help="the same as --fmu-kind native")
    p.add_argument("--fmi-version", choices=["2", "3"], default="2", help="of the native FMUs (default 2)")
    p.add_argument("--fmu-dir", default=None,
                   help="folder of the FMUs (default build/native or build/fmus by kind; built if missing)")
    p.add_argument("--out", required=True, help="output folder")


def _unique(option: str, names: Sequence[str]) -> list[str]:
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise ConfigurationError(f"{option} {n} is given twice")
        seen.add(n)
    return list(names)


def _prepare(args: argparse.Namespace):
    """Check everything and build the plan and the sweep's arguments document; writes nothing in ``--out``."""
    from controllers.catalogue import SAMPLE_TIME_S

    from ..car import CarFmus, car_system
    from ..fmu_sources import car_fmus, prepare
    from ..spec import controller_names, load_scenario_source, make_run_spec
    from .design import make_design, parse_grid, parse_ranges
    from .keys import resolve_keys
    from .plan import SweepPlan
    from .request import fmu_digest, value_text
    from .state import SweepArguments, text_digest

    grid, ranges = parse_grid(args.param), parse_ranges(args.vary)
    if args.samples is not None and not ranges:
        raise ConfigurationError("--samples needs at least one --vary KEY=LO:HI")
    if args.workers is not None and args.workers < 1:
        raise ConfigurationError(f"--workers must be at least 1, got {args.workers}")
    if args.scheduler is not None and not args.scheduler.strip():
        raise ConfigurationError("--scheduler needs an address, e.g. tcp://127.0.0.1:8786")
    scenario_args = _unique("--scenario", args.scenario)
    controllers = _unique("--controller", controller_names(args.controller))
    sources = [load_scenario_source(s) for s in scenario_args]
    _unique("--scenario", [s.name for s in sources])
    requested = "native" if args.native else args.fmu_kind
    folder, kind = prepare(requested, Path(args.fmu_dir) if args.fmu_dir is not None else None, controllers,
                           fmi_version=int(args.fmi_version))

    def fmus_for(source, controller: str) -> CarFmus:
        return car_fmus(source, controller, kind=kind, folder=folder)

    step = args.step_size if args.step_size is not None else SAMPLE_TIME_S
    for source in sources:  # step, stop time and algorithm checked once per pair, as 'cosim run' does
        for c in controllers:
            make_run_spec(source, c, fmus_for(source, c), step_size=step, stop_time=args.stop_time,
                          algorithm=args.algorithm)
    fmus = {(s.name, c): fmus_for(s, c) for s in sources for c in controllers}
    systems = {c: car_system(fmus[(sources[0].name, c)], c, scenario_text=sources[0].text,
                             two_track=sources[0].scenario.two_track) for c in controllers}
    option_of = {a.key: "--param" for a in grid} | {r.key: "--vary" for r in ranges}
    keys = resolve_keys(list(option_of), option_of, sources, systems)
    design = make_design(grid, ranges, keys, args.samples, args.seed)
    plan = SweepPlan(sources, controllers, fmus_for, design, step, args.stop_time, args.algorithm)
    files = sorted({Path(p) for f in fmus.values() for p in (f.road, f.vehicle, f.controller)})
    arguments = SweepArguments(
        scenarios=tuple(s.name for s in sources), controllers=tuple(controllers),
        param=tuple((a.key, tuple(value_text(_as(keys[a.key], v)) for v in a.values)) for a in grid),
        vary=tuple((r.key, value_text(_as(keys[r.key], r.low)), value_text(_as(keys[r.key], r.high)))
                   for r in ranges),
        samples=args.samples, seed=args.seed, step_size=step, stop_time=args.stop_time, algorithm=args.algorithm,
        scenario_digests={s.name: text_digest(s.text) for s in sources},
        fmu_digests={p.name: fmu_digest(p)[:16] for p in files})
    return plan, arguments


def _as(key, text: str):
    value = float(text)
    return int(value) if key.integer else value


@contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """Hold ``OUT/.sweep.lock`` for the sweep: a second ``cosim sweep`` on the same folder is refused."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    path = out / ".sweep.lock"
    with open(path, "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ConfigurationError(f"another cosim sweep is running in {out}") from None
        try:
            yield
        finally:
            path.unlink(missing_ok=True)
            fcntl.flock(fh, fcntl.LOCK_UN)


def _statuses(out: Path, rows: int) -> Counter[str]:
    """How many rows of ``sweep.parquet`` have each status."""
    from .table import read_columns

    return Counter(read_columns(out, ["status"]).get("status", [])) if rows else Counter()


def _progress(total: int, initial: int):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", desc="sweep", file=sys.stderr, mininterval=0.5,
                smoothing=0.1, dynamic_ncols=True)


def run_sweep(args: argparse.Namespace) -> int:
    """Run ``cosim sweep`` with parsed ``args``; returns the exit code (bad input raises ConfigurationError).

    Parameters
    ----------
    args
        The parsed options (:func:`add_arguments`).
    """
    from contextlib import ExitStack

    from .engine import evaluate, local_client, remote_client
    from .report import write_report
    from .state import STATE_NAME, check_resume, write_state
    from .table import PARQUET_NAME, PartWriter, consolidate, finished_keys, make_row

    out = Path(args.out)
    if args.resume:
        plan, arguments = _prepare(args)
        check_resume(out, arguments)
        done = finished_keys(out)
    else:
        if (out / STATE_NAME).exists():
            raise ConfigurationError(f"{out} already holds a sweep ({STATE_NAME}); give --resume to complete it, "
                                     "or another --out")
        plan, arguments = _prepare(args)
        done = set()
    total = len(plan)
    with ExitStack() as stack:
        if args.scheduler is not None:
            client = stack.enter_context(remote_client(args.scheduler))
            where = f"the Dask cluster at {args.scheduler}"
        out.mkdir(parents=True, exist_ok=True)
        stack.enter_context(_exclusive(out))
        write_state(out, arguments, runs=total, completed=False)
        if args.scheduler is None:
            workers = args.workers or os.cpu_count() or 1
            scratch = out / ".dask-scratch"
            stack.callback(shutil.rmtree, scratch, True)
            client = stack.enter_context(local_client(workers, scratch=scratch))
            where = f"a local Dask cluster of {workers} worker process{'es' if workers > 1 else ''}"
        todo = total - len(done)
        print(f"sweep: {total} runs ({len(plan.design)} design point(s) x {len(plan.sources)} scenario(s) x "
              f"{len(plan.controllers)} controller(s)), {len(done)} done, {todo} to do, on {where} -> {out}",
              file=sys.stderr)
        writer = PartWriter(out)
        lost: list[str] = []
        bar = stack.enter_context(_progress(total, len(done)))
        in_flight: dict[str, object] = {}

        def requests():
            for run in plan.runs():
                if run.key in done:
                    continue
                done.add(run.key)
                if run.request is None:  # an invalid specification: its row, no task
                    writer.add(make_row(run.scenario, run.controller, run.sample, run.values, status="failed",
                                        error=run.error, wall_time_s=0.0, run_key=run.key, metrics=None))
                    bar.update(1)
                    continue
                in_flight[run.key] = run
                yield run.request

        try:
            for request, outcome in evaluate(requests(), client=client):
                run = in_flight.pop(request.key)
                if outcome.status == "interrupted":
                    lost.append(f"{request.label}: {outcome.error}")
                    done.discard(request.key)
                    continue
                writer.add(make_row(run.scenario, run.controller, run.sample, run.values, status=outcome.status,
                                    error=outcome.error, wall_time_s=outcome.wall_time_s, run_key=request.key,
                                    metrics=outcome.metrics))
                bar.update(1)
        except KeyboardInterrupt:
            bar.close()
            writer.flush()
            rows = consolidate(out)
            write_state(out, arguments, runs=total, completed=False, counts=_statuses(out, rows))
            print(f"cosim: error: interrupted; {rows} of {total} runs are in {out / PARQUET_NAME} "
                  "(--resume with the same arguments completes the sweep)", file=sys.stderr)
            return 130
        bar.close()
        writer.flush()
    rows = consolidate(out)
    statuses = _statuses(out, rows)
    complete = rows == total and not lost
    write_state(out, arguments, runs=total, completed=complete, counts=statuses)
    report = write_report(out, plan) if rows else None
    bad = statuses["failed"] + statuses["partial"]
    print(f"sweep: {rows} of {total} runs in {out / PARQUET_NAME} ("
          + ", ".join(f"{n} {s}" for s, n in sorted(statuses.items())) + (f"); report: {report}" if report else ")"))
    if lost:
        print(f"cosim: error: {len(lost)} run(s) were interrupted on their worker (--resume runs them); "
              f"first: {lost[0]}", file=sys.stderr)
        return 1
    if bad:
        print(f"cosim: error: {bad} run(s) failed or stopped early (see status and error in {PARQUET_NAME})",
              file=sys.stderr)
        return 1
    return 0
