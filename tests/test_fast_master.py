"""The compiled inner loop (cosim.master.fastloop) against the Python loop, the bounded recording, the limits before
a run and the Gauss-Seidel ordering at scale.

Every comparison of the two loops requires the recorded samples to be equal **bit for bit** (``tobytes()``), the
same partial flag, error line, covered time and step count: no tolerance anywhere in this file.
"""
from __future__ import annotations

import ctypes
import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.master import fastloop
from cosim.master.algorithm import FixedStepAlgorithm, gauss_seidel_order
from cosim.master.errors import ConfigurationError
from cosim.master.execution import Execution, simulate_system
from cosim.master.observers import LastValueObserver, Observer, TimeSeriesObserver
from cosim.master.results import write_csv
from cosim.master.system import Component, System, connect
from tests.support import require_compiler
from tests.test_fmi3_master import _mixed_system
from tests.test_master import chain, failing_system

REPO = Path(__file__).resolve().parents[1]
H = 0.01


@pytest.fixture(scope="module")
def fmus(cosim_test_fmus):
    require_compiler()
    return cosim_test_fmus


def run_both(system: System, **kwargs):
    """The same run on the Python loop and on the compiled loop; asserts they agree bit for bit."""
    py = simulate_system(system, loop="python", **kwargs)
    fast = simulate_system(system, loop="compiled", **kwargs)
    assert (py.loop, fast.loop) == ("python", "compiled")
    assert_same(py, fast)
    return py, fast


def assert_same(py, fast) -> None:
    assert py.samples.dtype == fast.samples.dtype
    assert py.samples.tobytes() == fast.samples.tobytes()
    assert (py.partial, py.error, py.simulated_time_s, py.timing.steps) == \
        (fast.partial, fast.error, fast.simulated_time_s, fast.timing.steps)


# --- the test FMU systems of tests/test_master.py -------------------------------------------------------------

def _systems(f):
    src_gain = [Component("src", f["source"], {"slope": 1.5}), Component("gain", f["gain"], {"k": 2.0})]
    return {
        "chain": chain(f),
        "chain-listed-backwards": chain(f, order=("i2", "i1", "src")),
        "lag": System([Component("src", f["source"], {"level": 2.0}), Component("lag", f["lag"], {"a": 3.0, "x0": .5})],
                      [connect("src.y_const", "lag.u")]),
        "feedthrough": System(src_gain, [connect("src.y_ramp", "gain.u")]),
        "feedthrough-reversed": System(src_gain[::-1], [connect("src.y_ramp", "gain.u")]),
        "real-integer-boolean": System(
            [Component("src", f["source"]), Component("gain", f["gain"], {"k": -3.0, "offset": 7})],
            [connect("src.y_ramp", "gain.u"), connect("src.count", "gain.n"), connect("src.flag", "gain.enable")]),
        "parameters": System([Component("src", f["source"], {"amplitude": 0.5, "omega": 3.0, "count_start": 5}),
                              Component("gain", f["gain"], {"enable": False, "u": 4.0})]),
        "two-instances": System([Component("src", f["source"], {"level": 2.0}), Component("ramp", f["lag"]),
                                 Component("decay", f["lag"], {"a": 1.0, "x0": 3.0})],
                                [connect("src.y_const", "ramp.u")]),
        "loop": System([Component("src", f["source"], {"omega": np.e}), Component("lag", f["lag"], {"a": 0.7}),
                        Component("gain", f["gain"], {"k": 1.3})],
                       [connect("src.y_sin", "gain.u"), connect("gain.y", "lag.u"),
                        connect("src.flag", "gain.enable")]),
    }


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", ["chain", "chain-listed-backwards", "lag", "feedthrough", "feedthrough-reversed",
                                  "real-integer-boolean", "parameters", "two-instances", "loop"])
def test_the_compiled_loop_records_what_the_python_loop_records(fmus, name, algorithm):
    py, _ = run_both(_systems(fmus)[name], stop_time=0.5, step_size=H, algorithm=algorithm)
    assert not py.partial and len(py.samples) == 51


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_decimation_with_a_shortened_last_step(fmus, algorithm):
    # src every 3rd step, gain every 2nd; 1.0 s / 0.1 s = 10 steps: both last steps are shortened
    run_both(_systems(fmus)["real-integer-boolean"], stop_time=1.0, step_size=0.1, algorithm=algorithm,
             decimation={"src": 3, "gain": 2})
    py, _ = run_both(System([Component("src", fmus["source"], {"slope": 1.0})]), stop_time=1.0, step_size=0.1,
                     algorithm=algorithm, decimation={"src": 3})
    assert list(py.samples["src.count"]) == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 4]


def test_a_failing_fmu_gives_the_same_partial_rows_and_error_line(fmus):
    py, fast = run_both(failing_system(fmus, mode=0), stop_time=1.0, step_size=H)
    assert fast.partial and fast.error.startswith("FMU 'bad': fmi2DoStep returned fmi2Discard at t=0.05 s: input u")
    assert len(fast.samples) == 6 and fast.timing.steps == 5


def test_a_python_exception_in_a_pythonfmu_fmu_stops_both_loops_alike(fmus):
    # fmi2Fatal from a pythonfmu FMU can corrupt the heap at exit (see tests/test_master.py): child processes
    script = ("import json, sys\nfrom cosim.master.execution import simulate_system\n"
              "from tests.test_master import failing_system\nfmus = json.loads(sys.argv[1])\n"
              "r = simulate_system(failing_system(fmus, 1), stop_time=1.0, step_size=0.01, loop=sys.argv[2])\n"
              "print('RESULT ' + json.dumps({'loop': r.loop, 'error': r.error, 'rows': r.samples.tobytes().hex()}),"
              " flush=True)\n")
    arg = json.dumps({k: str(v) for k, v in fmus.items()})
    out = {}
    for loop in ("python", "compiled"):
        proc = subprocess.run([sys.executable, "-c", script, arg, loop], cwd=REPO, capture_output=True, text=True,
                              timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        assert lines, proc.stdout + proc.stderr
        out[loop] = json.loads(lines[-1][len("RESULT "):])
    assert (out["python"]["loop"], out["compiled"]["loop"]) == ("python", "compiled")
    assert out["python"]["error"] == out["compiled"]["error"] and "fmi2Fatal at t=0.05 s" in out["python"]["error"]
    assert out["python"]["rows"] == out["compiled"]["rows"]


def test_progress_and_ctrl_c_at_the_same_points(fmus):
    seen: dict[str, list[float]] = {"python": [], "compiled": []}
    results = {}
    for loop in seen:
        def progress(t, stop, calls=seen[loop]):
            calls.append(t)
            if t >= 0.3:
                raise KeyboardInterrupt
        results[loop] = simulate_system(chain(fmus), stop_time=1.0, step_size=H, progress=progress, loop=loop)
    assert_same(results["python"], results["compiled"])
    assert seen["python"] == seen["compiled"] and results["python"].error.startswith("interrupted by the user")
    full = {loop: [] for loop in seen}
    for loop in full:
        simulate_system(chain(fmus), stop_time=1.37, step_size=H, loop=loop,
                        progress=lambda t, s, calls=full[loop]: calls.append(t))
    assert full["python"] == full["compiled"] and full["python"][-1] == 1.37 and len(full["python"]) > 100


def test_observers_on_the_compiled_loop_and_an_observer_that_needs_python(fmus):
    outcomes = {}
    for loop in ("python", "compiled"):
        last, series = LastValueObserver(), TimeSeriesObserver(["i2.x", "src.count", "src.flag"], chunk_rows=7)
        run = Execution(chain(fmus), FixedStepAlgorithm(H), stop_time=0.5, observers=[series, last], loop=loop).run()
        outcomes[loop] = (run.loop, series.result().tobytes(), last.values(), last.time)
    assert outcomes["compiled"][0] == "compiled" and outcomes["python"][1:] == outcomes["compiled"][1:]

    class Counter(Observer):
        def __init__(self):
            self.calls = 0

        def record(self, k, time):
            self.calls += 1

    counter = Counter()
    run = Execution(chain(fmus), FixedStepAlgorithm(H), stop_time=0.5, observers=[counter]).run()
    assert run.loop == "python" and counter.calls == 51  # auto: an observer that records in Python
    with pytest.raises(ConfigurationError, match="loop='compiled' cannot run this execution: observer Counter"):
        Execution(chain(fmus), FixedStepAlgorithm(H), stop_time=0.5, observers=[Counter()], loop="compiled").run()


# --- hand-written C FMUs, FMI 2.0 and 3.0 in one system --------------------------------------------------------

@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("decimation", [None, {"a3": 2, "b2": 3}])
def test_mixed_fmi2_fmi3_c_fmus(cosim_test_fmus, accumulator_fmu, accumulator3_fmu, algorithm, decimation):
    system = _mixed_system(cosim_test_fmus["source"], accumulator_fmu, accumulator3_fmu)
    py, _ = run_both(system, stop_time=1.0, step_size=H, algorithm=algorithm, decimation=decimation)
    assert len(set(py.samples["b2.m"])) > 15 and np.ptp(py.samples["b2.x"]) > 0.01
    if decimation is None:
        assert 0 < py.samples["b2.c"].sum() < len(py.samples)


class _Tripwire(Execution):
    """An execution whose FMU ``component`` fails in its ``nth`` call of ``call`` (wrapping the FMU's function).

    ``effect``: an FMI status to return instead of calling the FMU, or ``"terminate"`` / ``"early"`` (FMI 3.0
    doStep output flags). The wrapper is installed before the value blocks are built, so both loops call it.
    """

    def __init__(self, *args, component, call, nth, effect, **kwargs):
        super().__init__(*args, **kwargs)
        self.trip = (component, call, nth, effect)
        self.calls = 0
        self._thunks = []

    def _load(self, workdir):
        super()._load(workdir)
        component, call, nth, effect = self.trip
        sim = self.simulators[component]
        real_fn = sim._do_step_fn if call.endswith("DoStep") else sim._raw[call]
        real_address = ctypes.cast(real_fn, ctypes.c_void_p).value
        if call == "fmi3DoStep":
            proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                                     *[ctypes.c_void_p] * 4)  # the output flags and time, by address
        elif call == "fmi2DoStep":
            proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
        else:
            extra = [ctypes.c_size_t] if call.startswith("fmi3") else []
            proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                                     *extra)
        real = proto(real_address)

        def wrapper(*args):
            self.calls += 1
            if self.calls == nth and isinstance(effect, int):
                return effect
            status = real(*args)
            if self.calls == nth:
                ctypes.c_bool.from_address(args[5 if effect == "terminate" else 6]).value = True
            return status

        thunk = proto(wrapper)
        self._thunks.append(thunk)
        if call.endswith("DoStep"):
            sim._do_step_fn = thunk
        else:
            sim._raw = {**sim._raw, call: thunk}


@pytest.mark.parametrize("component, call, nth, effect, expected", [
    ("a2", "fmi2SetReal", 12, 3, "FMU 'a2': fmi2SetReal returned fmi2Error at t=0.08 s"),
    ("a2", "fmi2GetInteger", 7, 3, "FMU 'a2': fmi2GetInteger returned fmi2Error at t=0.04 s"),
    ("a2", "fmi2DoStep", 9, 2, "FMU 'a2': fmi2DoStep returned fmi2Discard at t=0.08 s"),
    ("a3", "fmi3SetBoolean", 10, 3, "FMU 'a3': fmi3SetBoolean returned fmi3Error at t=0.07 s"),
    ("a3", "fmi3GetFloat64", 30, 4, "FMU 'a3': fmi3GetFloat64 returned fmi3Fatal at t=0.27 s"),
    ("a3", "fmi3DoStep", 20, 3, "FMU 'a3': fmi3DoStep returned fmi3Error at t=0.19 s"),
    ("a3", "fmi3DoStep", 5, "terminate", "FMU 'a3': fmi3DoStep failed at t=0.04 s: the FMU asked to terminate"),
    ("a3", "fmi3DoStep", 6, "early", "FMU 'a3': fmi3DoStep failed at t=0.05 s: the FMU returned early at t=0.06"),
])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_every_kind_of_fmu_failure_mid_run(cosim_test_fmus, accumulator_fmu, accumulator3_fmu, component, call,
                                           nth, effect, expected, algorithm):
    system = _mixed_system(cosim_test_fmus["source"], accumulator_fmu, accumulator3_fmu)
    runs = {}
    for loop in ("python", "compiled"):
        series, last = TimeSeriesObserver(), LastValueObserver()
        execution = _Tripwire(system, FixedStepAlgorithm(H, method=algorithm), stop_time=1.0, observers=[series, last],
                              loop=loop, component=component, call=call, nth=nth, effect=effect)
        runs[loop] = (execution.run(), last.values(), last.time, execution.calls)
    (py, py_last, py_t, py_calls), (fast, fast_last, fast_t, fast_calls) = runs["python"], runs["compiled"]
    assert fast.loop == "compiled" and fast.partial and fast.error.startswith(expected), fast.error
    assert_same(py, fast)
    assert (py_last, py_t, py_calls) == (fast_last, fast_t, fast_calls) and py_calls == nth


# --- the car: pythonfmu and native FMUs, FMI 2.0 and 3.0 -------------------------------------------------------

def _car(folder: Path, controller: str = "lqr-ca") -> System:
    from cosim.study.car import car_system
    from plant.scenarios import builtin_scenarios

    return car_system(folder, controller, scenario_text=Path(builtin_scenarios()["two-bumps"]).read_text())


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_car_with_pythonfmu_fmus(built_fmus, algorithm):
    from cosim.study.experiment import RESULT_COLUMNS

    require_compiler()
    py, _ = run_both(_car(built_fmus), stop_time=1.0, step_size=1e-3, algorithm=algorithm, record=RESULT_COLUMNS,
                     names="flat")
    assert np.max(np.abs(py.samples["roll"])) > 0 or np.max(np.abs(py.samples["heave"])) > 0


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("fmi", [2, 3, "mixed"])
def test_the_car_with_native_fmus(native_fmus, native3_fmus, fmi, algorithm):
    system = _car(native_fmus if fmi == 2 else native3_fmus)
    if fmi == "mixed":  # an FMI 2.0 vehicle between an FMI 3.0 road and controller
        system.components[1].fmu = native_fmus / system.components[1].fmu.name
    py, fast = run_both(system, stop_time=4.0, step_size=1e-3, algorithm=algorithm)
    assert np.max(np.abs(py.samples["vehicle.heave"])) > 1e-3
    assert fast.timing.loop_s < py.timing.loop_s  # what the kernel is for (typically 10x)


# --- the kernel itself -----------------------------------------------------------------------------------------

def test_the_kernel_is_compiled_once_into_the_cache(tmp_path, monkeypatch):
    require_compiler()
    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(fastloop, "_TRIED", False)
    monkeypatch.setattr(fastloop, "_KERNEL", None)
    assert fastloop.kernel() is not None and fastloop.unavailable_reason() is None
    built = list((tmp_path / "fastloop").glob("fastloop-*.so"))
    assert len(built) == 1 and not list((tmp_path / "fastloop").glob("*.part"))
    stamp = built[0].stat().st_mtime_ns
    monkeypatch.setattr(fastloop, "_TRIED", False)
    assert fastloop.kernel() is not None and built[0].stat().st_mtime_ns == stamp  # loaded, not rebuilt


def test_without_a_compiler_auto_runs_python_and_compiled_says_why(fmus, monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setattr(fastloop, "_TRIED", False)
    monkeypatch.setattr(fastloop, "_KERNEL", None)
    monkeypatch.setattr(fastloop, "_REASON", None)
    assert simulate_system(chain(fmus), stop_time=0.1, step_size=H).loop == "python"
    with pytest.raises(ConfigurationError, match=r"loop='compiled': no C compiler"):
        simulate_system(chain(fmus), stop_time=0.1, step_size=H, loop="compiled")
    monkeypatch.setenv("COSIM_LOOP", "python")  # the environment picks the loop of auto
    monkeypatch.setattr(fastloop, "_TRIED", False)
    monkeypatch.delenv("CC")
    assert simulate_system(chain(fmus), stop_time=0.1, step_size=H).loop == "python"


# --- bounded recording and CSV --------------------------------------------------------------------------------

def _reference_write_csv(path: Path, result: np.ndarray) -> None:
    """write_csv as it was before it became bounded (whole columns of repr strings)."""
    names = result.dtype.names
    columns = [[repr(x) for x in result[n].astype(np.float64).tolist()] if result[n].dtype.kind == "f"
               else [str(int(x)) for x in result[n].tolist()] for n in names]
    path.write_text("\n".join([",".join(names)] + [",".join(row) for row in zip(*columns)]) + "\n")


def test_write_csv_writes_what_it_wrote_before_in_blocks(tmp_path):
    rng = np.random.default_rng(7)
    n = 10_000  # more than two blocks
    r = np.zeros(n, dtype=[("time", float), ("a", float), ("b", np.int32), ("c", bool), ("d", np.float32)])
    r["time"], r["a"] = np.arange(n) * 1e-3, rng.normal(size=n) * 10.0 ** rng.integers(-30, 30, n)
    r["b"], r["c"], r["d"] = rng.integers(-2**31, 2**31 - 1, n), rng.integers(0, 2, n), rng.normal(size=n)
    r["a"][:4] = [np.nan, np.inf, -0.0, 5e-324]
    _reference_write_csv(tmp_path / "before.csv", r)
    write_csv(tmp_path / "now.csv", r)
    assert (tmp_path / "now.csv").read_bytes() == (tmp_path / "before.csv").read_bytes()
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize("loop", ["python", "compiled"])
def test_streaming_to_csv_gives_write_csv_s_file_complete_and_partial(fmus, tmp_path, loop):
    system = _systems(fmus)["real-integer-boolean"]
    whole = simulate_system(system, stop_time=1.0, step_size=H, loop=loop)
    write_csv(tmp_path / "reference.csv", whole.samples)
    obs = TimeSeriesObserver(csv=tmp_path / "streamed.csv", keep=False, chunk_rows=16)
    run = Execution(system, FixedStepAlgorithm(H), stop_time=1.0, observers=[obs], loop=loop).run()
    assert run.samples is None and obs.memory_need(10**9) == 8 * 16 * (1 + 8)  # one chunk, whatever the duration
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "reference.csv").read_bytes()

    failed = simulate_system(failing_system(fmus, 0), stop_time=1.0, step_size=H, loop=loop)
    write_csv(tmp_path / "partial_ref.csv", failed.samples, partial=True, error=failed.error)
    kept = simulate_system(failing_system(fmus, 0), stop_time=1.0, step_size=H, loop=loop,
                           csv=tmp_path / "partial.csv")
    assert kept.samples.tobytes() == failed.samples.tobytes()
    assert (tmp_path / "partial.csv").read_bytes() == (tmp_path / "partial_ref.csv").read_bytes()
    assert (tmp_path / "partial.csv.partial").read_text() == failed.error + "\n"
    assert not list(tmp_path.glob("*.tmp"))


# --- limits before the run -------------------------------------------------------------------------------------

def test_absurd_runs_are_refused_before_anything_is_loaded():
    nowhere = System([Component("x", Path("/nonexistent/x.fmu"))])

    def make(stop, h=1e-3, **kw):
        return Execution(nowhere, FixedStepAlgorithm(h), stop_time=stop, **kw)

    with pytest.raises(ConfigurationError, match=r"1e\+12 steps, more than max_steps=100000000"):
        make(1e9)  # 517 TiB of samples were asked for here
    for stop in (float("inf"), float("nan")):
        with pytest.raises(ConfigurationError, match="stop_time must be a finite number"):
            make(stop)
    with pytest.raises(ConfigurationError, match="step_size must be a finite number"):
        make(1.0, h=float("inf"))
    with pytest.raises(ConfigurationError, match=r"1e-09 s is too small for times up to 1000000000\.000001 s: t \+ h"):
        Execution(nowhere, FixedStepAlgorithm(1e-9), start_time=1e9, stop_time=1e9 + 1e-6)
    assert make(1e5, max_steps=10**8).n_steps == 10**8  # the limit itself is allowed; max_steps= lifts it
    assert make(1e6, max_steps=10**9).n_steps == 10**9


def test_recording_that_needs_too_much_memory_is_refused_before_loading(fmus):
    with pytest.raises(ConfigurationError, match=r"needs \d+ MiB, more than max_record_bytes=1000000"):
        simulate_system(chain(fmus), stop_time=1000.0, step_size=H, max_record_bytes=1_000_000)
    run = simulate_system(chain(fmus), stop_time=0.1, step_size=H, max_record_bytes=1_000_000)
    assert not run.partial


# --- Gauss-Seidel order ----------------------------------------------------------------------------------------

def _reference_order(system: System) -> list[str]:
    """gauss_seidel_order as it was (quadratic), for comparison."""
    names = system.names
    feeders = {n: set() for n in names}
    for con in system.connections:
        if con.source_component != con.target_component:
            feeders[con.target_component].add(con.source_component)
    placed, left = [], list(names)
    while left:
        ready = [n for n in left if not (feeders[n] - set(placed))]
        nxt = ready[0] if ready else left[0]
        placed.append(nxt)
        left.remove(nxt)
    return placed


def test_gauss_seidel_order_is_the_same_as_before_on_random_graphs():
    rng = random.Random(2024)
    for trial in range(300):
        n = rng.randint(1, 12)
        names = [f"c{i}" for i in rng.sample(range(100), n)]
        cons = [connect(f"{rng.choice(names)}.y{rng.randint(0, 2)}", f"{rng.choice(names)}.u{j}")
                for j in range(rng.randint(0, 3 * n))]
        system = System([Component(m, Path(f"{m}.fmu")) for m in names], cons)
        assert gauss_seidel_order(system) == _reference_order(system), trial


def test_gauss_seidel_order_of_10000_components_is_fast():
    n = 10_000
    comps = [Component(f"c{i}", Path("x.fmu")) for i in range(n)]
    # listed backwards along a chain, with a feedback cycle every 100 components and a self-connection
    cons = [connect(f"c{i + 1}.y", f"c{i}.u") for i in range(n - 1)]
    cons += [connect(f"c{i}.y", f"c{i + 50}.fb") for i in range(0, n - 50, 100)] + [connect("c5.y", "c5.self")]
    system = System(comps, cons)
    started = time.perf_counter()
    order = gauss_seidel_order(system)
    elapsed = time.perf_counter() - started
    assert elapsed < 5.0 and sorted(order) == sorted(system.names)
    assert order[0] == "c9999"  # the only component without feeders
    small = System(comps[:300], [c for c in cons if int(c.source_component[1:]) < 300
                                 and int(c.target_component[1:]) < 300])
    assert gauss_seidel_order(small) == _reference_order(small)
