"""``cosim sweep`` on real Dask clusters: a LocalCluster of two workers (rows equal to ``cosim run`` bit for bit),
an external ``dask scheduler`` with two ``dask worker`` processes one of which is SIGKILLed mid-sweep, Ctrl-C
and ``--resume``, bad input.  Short runs (0.5 s of simulated time) keep the file within ~2 minutes."""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from cosim.cli import main
from cosim.study.sweep.table import PARQUET_NAME, flatten_metrics

pytestmark = pytest.mark.fmu

DASK = str(Path(sys.executable).with_name("dask"))
#: metrics that differ between two runs of the same specification (the wall clock)
CLOCK_METRICS = {"run.wall_time_s", "run.real_time_factor"}


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory, built_fmus) -> Path:
    """The FMUs the sweeps use, without a build manifest (so no staleness check runs per command)."""
    folder = tmp_path_factory.mktemp("sweep_fmus")
    for name in ("Road", "Vehicle", "Passive", "Skyhook"):
        shutil.copy(built_fmus / f"{name}.fmu", folder / f"{name}.fmu")
    return folder


class _Stderr:
    """Reads a child's stderr in the background; tells how many runs the progress bar shows done."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.text = ""
        self._thread = threading.Thread(target=self._read, args=(proc.stderr,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for chunk in iter(lambda: stream.read1(4096), b""):
            self.text += chunk.decode("utf-8", "replace")

    def done(self) -> int:
        counts = re.findall(r"\| (\d+)/\d+ \[", self.text)
        return int(counts[-1]) if counts else 0

    def wait_done(self, n: int, proc: subprocess.Popen, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while self.done() < n:
            assert proc.poll() is None, f"the sweep ended early: {self.text[-2000:]}"
            assert time.monotonic() < deadline, f"no {n} runs done in {timeout} s: {self.text[-2000:]}"
            time.sleep(0.05)

    def finish(self) -> str:
        self._thread.join(timeout=10)
        return self.text


def _sweep_command(*args) -> list[str]:
    return [sys.executable, "-m", "cosim", "sweep", *[str(a) for a in args]]


#: starts the sweep with SIGINT at its default, as a foreground command in a terminal has it: a test run launched in
#: the background of a non-interactive shell inherits SIGINT ignored (pytest-xdist's workers pass that on), and a
#: child that ignores SIGINT never sees the Ctrl-C the test sends
_AS_IN_A_TERMINAL = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
                     "os.execv(sys.executable, [sys.executable, '-m', 'cosim', 'sweep', *sys.argv[1:]])")


def _start(*args) -> tuple[subprocess.Popen, _Stderr]:
    command = [sys.executable, "-c", _AS_IN_A_TERMINAL, *[str(a) for a in args]]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return proc, _Stderr(proc)


def _rows(out: Path) -> list[dict]:
    return pq.read_table(out / PARQUET_NAME).to_pylist()


def _same_row(a: dict, b: dict) -> bool:
    """Rows equal field for field, NaN equal to NaN (e.g. the ARB shortfall of a passive car)."""
    def same(x, y) -> bool:
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))
    return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)


def _assert_each_run_once(rows: list[dict], expected: int) -> None:
    keys = [r["run_key"] for r in rows]
    assert len(keys) == expected and len(set(keys)) == expected
    points = [(r["scenario"], r["controller"], r["sample"]) for r in rows]
    assert len(set(points)) == expected


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b or (b is None and isinstance(a, float) and math.isnan(a))  # metrics.json writes NaN as null


# ---------------------------------------------------------------------------------------------------
def test_local_cluster_sweep_rows_equal_cosim_run(tmp_path, fmu_dir, capsys):
    out = tmp_path / "sweep"
    proc = subprocess.run(_sweep_command(
        "--scenario", "iso8608-c-60", "--controller", "passive", "skyhook",
        "--param", "vehicle.k_t=-1,250000,1e12", "--vary", "mass=1700:2100", "--vary", "road.seed=0:99",
        "--samples", "2", "--stop-time", "0.5", "--workers", "2", "--fmu-dir", fmu_dir, "--out", out),
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr  # some samples fail: their rows say why, the sweep goes on
    assert "Traceback" not in proc.stderr
    assert "run(s) failed or stopped early" in proc.stderr.splitlines()[-1]
    rows = _rows(out)
    _assert_each_run_once(rows, 3 * 2 * 2)
    by_kt = {kt: [r for r in rows if r["vehicle.k_t"] == kt] for kt in (-1.0, 250000.0, 1e12)}
    assert {r["status"] for r in by_kt[-1.0]} == {"failed"}  # refused by the vehicle parameters
    assert all("k_t" in r["error"] and r["rms.roll_deg"] is None for r in by_kt[-1.0])
    assert {r["status"] for r in by_kt[1e12]} == {"partial"}  # an FMU stopped it (infinite states)
    assert all("fmi2Discard" in r["error"] for r in by_kt[1e12])
    ok = by_kt[250000.0]
    assert {r["status"] for r in ok} == {"ok"} and all(r["error"] is None for r in ok)
    # the controllers see the same cars and roads
    for sample in (0, 1):
        values = {(r["mass"], r["road.seed"]) for r in rows if r["sample"] == sample}
        assert len(values) == 1
    assert all(isinstance(r["road.seed"], int) and 0 <= r["road.seed"] <= 99 for r in rows)
    for name in ("sweep.csv", "sweep.json", "report.md"):
        assert (out / name).is_file()
    report = (out / "report.md").read_text()
    assert "Improvement over passive on the same samples" in report and "Spearman" in report
    assert "Worst case of each controller" in report and "fmi2Discard" in report
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "iso8608-c-60-distribution.png" in figures and "iso8608-c-60-improvement.png" in figures
    assert "iso8608-c-60-sensitivity-mass.png" in figures
    assert not (out / ".dask-scratch").exists() and not (out / "parts").exists()

    # every ok row is `cosim run` of the same specification, bit for bit
    template = (Path(__file__).parents[1] / "plant" / "scenarios" / "iso8608-c-60.toml").read_text()
    for row in [next(r for r in ok if r["controller"] == c) for c in ("passive", "skyhook")]:
        scenario = tmp_path / f"road-{row['road.seed']}.toml"
        scenario.write_text(template.replace("seed = 3 ", f"seed = {row['road.seed']} ", 1))
        run_dir = tmp_path / f"run-{row['controller']}-{row['sample']}"
        code = main(["run", "--scenario", str(scenario), "--controller", row["controller"], "--stop-time", "0.5",
                     "--param", f"mass={row['mass']!r}", "--param", "vehicle.k_t=250000",
                     "--fmu-dir", str(fmu_dir), "--out", str(run_dir)])
        capsys.readouterr()
        assert code == 0
        metrics = flatten_metrics(json.loads((run_dir / "metrics.json").read_text()))
        compared = [k for k in metrics if k not in CLOCK_METRICS]
        assert len(compared) > 20
        different = {k: (row[k], metrics[k]) for k in compared if not _same(row[k], metrics[k])}
        assert not different


# ---------------------------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_remote_cluster_reruns_the_runs_of_a_killed_worker(tmp_path, fmu_dir):
    from distributed import Client

    log = open(tmp_path / "cluster.log", "wb")
    procs: list[subprocess.Popen] = []
    try:
        address = f"tcp://127.0.0.1:{_free_port()}"
        procs.append(subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                                       "--no-dashboard"], stdout=log, stderr=log))
        workers = [subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
                                     "--no-dashboard", "--name", f"w{i}", "--local-directory", str(tmp_path / f"w{i}")],
                                    stdout=log, stderr=log) for i in range(2)]
        procs += workers
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=90)
            address_of = {pid: addr for addr, pid in client.run(os.getpid).items()}
            victim = workers[0]
            out = tmp_path / "sweep"
            sweep, stderr = _start("--scenario", "two-bumps", "--controller", "passive", "skyhook",
                                   "--vary", "mass=1700:2100", "--samples", "12", "--stop-time", "0.5",
                                   "--scheduler", address, "--fmu-dir", fmu_dir, "--out", out)
            procs.append(sweep)
            stderr.wait_done(1, sweep, timeout=120)
            deadline = time.monotonic() + 30
            while not client.processing().get(address_of[victim.pid]):  # kill it while it holds runs
                assert time.monotonic() < deadline and sweep.poll() is None, stderr.text[-2000:]
                time.sleep(0.01)
            victim.send_signal(signal.SIGKILL)
            victim.wait(timeout=10)
            rc = sweep.wait(timeout=180)
        text = stderr.finish()
        assert rc == 0, text[-2000:]
        rows = _rows(out)
        _assert_each_run_once(rows, 24)
        assert {r["status"] for r in rows} == {"ok"}
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()


# ---------------------------------------------------------------------------------------------------
def test_ctrl_c_keeps_the_finished_rows_and_resume_completes_the_sweep(tmp_path, fmu_dir, capsys):
    out = tmp_path / "sweep"

    def arguments(samples: int) -> list[str]:
        return [str(a) for a in ("--scenario", "two-bumps", "--controller", "passive", "skyhook", "--vary",
                                 "mass=1700:2100", "--samples", samples, "--stop-time", "0.5", "--workers", "1",
                                 "--fmu-dir", fmu_dir, "--out", out)]

    args = arguments(12)
    sweep, stderr = _start(*args)
    try:
        stderr.wait_done(2, sweep, timeout=120)
        sweep.send_signal(signal.SIGINT)
        rc = sweep.wait(timeout=60)
    finally:
        _stop(sweep)
    text = stderr.finish()
    assert rc == 130, text[-2000:]
    assert "Traceback" not in text and "--resume" in text.splitlines()[-1]
    first = _rows(out)  # readable after the interrupt
    assert 2 <= len(first) < 24
    _assert_each_run_once(first, len(first))
    assert not (out / ".dask-scratch").exists()

    resumed = subprocess.run(_sweep_command(*args, "--resume"), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert f"{len(first)} done, {24 - len(first)} to do" in resumed.stderr
    rows = _rows(out)
    _assert_each_run_once(rows, 24)
    by_key = {r["run_key"]: r for r in rows}
    assert all(_same_row(by_key[r["run_key"]], r) for r in first)  # the finished runs were not redone
    assert json.loads((out / "sweep.json").read_text())["completed"] is True

    code = main(["sweep", *arguments(11), "--resume"])
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == ("cosim: error: --resume with different arguments: --samples 11 "
                                         "(the sweep was started with 12)")
    code = main(["sweep", *args])  # the same folder without --resume: refused
    assert code == 2 and "give --resume" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("extra, words", [
    (["--vary", "nope=1:2", "--samples", "2"], "--vary nope: no component has a parameter 'nope'"),
    (["--vary", "mass=2:2", "--samples", "2"], "empty range"),
    (["--vary", "mass=3:2", "--samples", "2"], "LO > HI"),
    (["--param", "mass=1800,heavy"], "expected a number, got 'heavy'"),
    (["--samples", "3"], "--samples needs at least one --vary"),
    (["--vary", "mass=1:2"], "--vary needs --samples"),
    (["--vary", "road.seed=0:9", "--samples", "2"], "scenario 'two-bumps' has no [road.random]"),
    (["--param", "controller.on_off=1"], "a Boolean parameter"),
    (["--param", "vehicle.nope=1"], "'vehicle' has no parameter 'nope'"),
    (["--workers", "0"], "--workers must be at least 1"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
    (["--controller", "nope"], "unknown controller 'nope'"),
])
def test_bad_sweep_input_is_one_line_exit_2_and_writes_nothing(tmp_path, fmu_dir, capsys, extra, words):
    out = tmp_path / "sweep"
    code = main(["sweep", "--scenario", "two-bumps", "--controller", "skyhook", "--fmu-dir", str(fmu_dir),
                 "--out", str(out), *extra])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("cosim: error:"), err
    assert words in lines[0]
    assert not out.exists()


def test_an_unreachable_scheduler_is_one_line_within_10_s(tmp_path, fmu_dir, capsys):
    out = tmp_path / "sweep"
    started = time.monotonic()
    code = main(["sweep", "--scenario", "two-bumps", "--controller", "passive", "--scheduler",
                 f"tcp://127.0.0.1:{_free_port()}", "--fmu-dir", str(fmu_dir), "--out", str(out)])
    elapsed = time.monotonic() - started
    err = capsys.readouterr().err
    assert code == 2 and elapsed < 10.0
    assert err.startswith("cosim: error: cannot reach the Dask scheduler at tcp://127.0.0.1:") and err.count("\n") == 1
    assert not out.exists()


# ---------------------------------------------------------------------------------------------------
def test_a_request_is_plain_data_that_gives_back_the_same_spec(fmu_dir):
    import pickle

    from cosim.study.car import CarFmus
    from cosim.study.spec import load_scenario_source, make_run_spec
    from cosim.study.sweep.request import RunRequest

    source = load_scenario_source("two-bumps")
    spec = make_run_spec(source, "skyhook", CarFmus.in_folder(fmu_dir, "skyhook"), stop_time=0.5,
                         params={"mass": "1950.5", "vehicle.k_t": "2.5e5"})
    request = RunRequest.from_spec(spec)
    assert pickle.loads(pickle.dumps(request)) == request
    again = request.to_spec()
    assert again.parameters == spec.parameters and again.vehicle_params == spec.vehicle_params
    assert (again.source.text, again.controller, again.stop_time, again.step_size) == \
        (spec.source.text, spec.controller, spec.stop_time, spec.step_size)
    assert RunRequest.from_spec(again).key == request.key


def test_the_worker_cache_extracts_each_fmu_once_until_it_changes(tmp_path, fmu_dir):
    from cosim.study.sweep.worker import FmuCache

    fmu = tmp_path / "Passive.fmu"
    shutil.copy(fmu_dir / "Passive.fmu", fmu)
    cache = FmuCache(root=tmp_path / "cache")
    first = cache.folder(fmu)
    assert (first / "modelDescription.xml").is_file()
    assert cache.folder(fmu) == first and len(list((tmp_path / "cache").iterdir())) == 1
    os.utime(fmu, ns=(time.time_ns(), time.time_ns() + 10**9))  # rebuilt
    second = cache.folder(fmu)
    assert second != first and (second / "modelDescription.xml").is_file() and not first.exists()
