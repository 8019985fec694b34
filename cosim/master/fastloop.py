"""The compiled inner loop: the master's step loop in C, for FMUs whose binaries the master loaded.

:class:`CompiledLoop` turns the transfer plan that
:meth:`~cosim.master.algorithm.FixedStepAlgorithm.setup` pre-resolved (the ``_Stage`` s: gathers from the
:class:`~cosim.master.algorithm.ValueBoard`, the value blocks' FMI get/set functions and buffers, the FMU's
``fmi2DoStep``/``fmi3DoStep``) and the observers' row layouts into C structs, and runs chunks of macro steps
in ``fastloop.c`` (this folder): the same FMI calls in the same order on the same buffers, at the same times
``t_k = start + k*h``, the same numpy conversions, recording into the observers' chunks. Results are
bit-identical to the Python loop.

The kernel is compiled on first use with the system C compiler (``$CC``, else ``cc``, else ``gcc``) into a
cache folder (``$COSIM_CACHE_DIR``, else ``$XDG_CACHE_HOME/cosim``, else ``~/.cache/cosim``; a temporary folder
if that is not writable), named after a digest of the source, compiler and flags, and loaded with ctypes.
Without a compiler (or when the compilation fails) :func:`kernel` returns None and says why
(:func:`unavailable_reason`); ``loop="auto"`` then runs the Python loop.

Calls return to Python after every chunk of at most :data:`MAX_CHUNK_STEPS` steps (and at the progress
points), where progress callbacks run and Ctrl-C is seen.  On an FMU failure the kernel stops and reports
stage, call, status and step; :meth:`CompiledLoop.run` then builds the same
:class:`~cosim.master.errors.SimulationError` the Python loop raises, with the FMU's last log message
(messages logged during a chunk are stamped with the simulator's time, which the kernel keeps).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .errors import SimulationError, one_line
from .fmi2_simulator import Fmi2Simulator
from .fmi3_simulator import Fmi3Simulator, Fmi3ValueBlock
from .simulator import ValueBlock

if TYPE_CHECKING:  # pragma: no cover
    from .algorithm import FixedStepAlgorithm, ValueBoard, _Stage
    from .observers import Observer

__all__ = ["kernel", "unavailable_reason", "why_not_compiled", "CompiledLoop", "MAX_CHUNK_STEPS", "SOURCE"]

SOURCE = Path(__file__).with_name("fastloop.c")
#: C flags of the kernel; ``-ffp-contract=off``: no fused multiply-add in ``start + k*h``
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-fPIC", "-shared")
ABI = 1
#: most macro steps per kernel call (a Ctrl-C waits at most this long)
MAX_CHUNK_STEPS = 1024

_MOVE_KINDS = {("f8", "f8"): 0, ("i4", "i4"): 1, ("b1", "b1"): 2, ("i4", "b1"): 3, ("b1", "i4"): 4,
               ("i4", "f8"): 5, ("b1", "f8"): 6}
_FAIL_SET, _FAIL_STEP, _FAIL_GET, _FAIL_TERMINATE, _FAIL_EARLY = 1, 2, 3, 4, 5


# --- the C structs (fastloop.c) --------------------------------------------------------------------

class _Move(ctypes.Structure):
    _fields_ = [("src", ctypes.c_void_p), ("dst", ctypes.c_void_p), ("n", ctypes.c_int64), ("kind", ctypes.c_int64)]


class _RowMove(ctypes.Structure):
    _fields_ = [("src", ctypes.c_void_p), ("offset", ctypes.c_int64), ("n", ctypes.c_int64),
                ("kind", ctypes.c_int64)]


class _Block(ctypes.Structure):
    _fields_ = [("fn", ctypes.c_void_p), ("vr", ctypes.c_void_p), ("values", ctypes.c_void_p), ("n", ctypes.c_int64)]


class _CStage(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("fmi", ctypes.c_int64),
                ("decimation", ctypes.c_int64),
                ("gather", ctypes.POINTER(_Move)), ("n_gather", ctypes.c_int64),
                ("writes", ctypes.POINTER(_Block)), ("n_writes", ctypes.c_int64),
                ("reads", ctypes.POINTER(_Block)), ("n_reads", ctypes.c_int64),
                ("publish", ctypes.POINTER(_Move)), ("n_publish", ctypes.c_int64),
                ("event_needed", ctypes.c_void_p), ("terminate", ctypes.c_void_p), ("early_return", ctypes.c_void_p),
                ("last_successful_time", ctypes.c_void_p),
                ("time", ctypes.c_double), ("fmu_seconds", ctypes.c_double)]


class _Sink(ctypes.Structure):
    _fields_ = [("base", ctypes.c_void_p), ("row0", ctypes.c_int64), ("stride", ctypes.c_int64),
                ("moves", ctypes.POINTER(_RowMove)), ("n_moves", ctypes.c_int64)]


class _Plan(ctypes.Structure):
    _fields_ = [("stages", ctypes.POINTER(_CStage)), ("n_stages", ctypes.c_int64),
                ("sinks", ctypes.POINTER(_Sink)), ("n_sinks", ctypes.c_int64),
                ("method", ctypes.c_int64), ("n_steps", ctypes.c_int64),
                ("start", ctypes.c_double), ("h", ctypes.c_double), ("now", ctypes.c_double),
                ("timing", ctypes.c_int64),
                ("fail_kind", ctypes.c_int64), ("fail_stage", ctypes.c_int64), ("fail_block", ctypes.c_int64),
                ("fail_status", ctypes.c_int64), ("fail_k", ctypes.c_int64)]


# --- compiling and loading -------------------------------------------------------------------------

_KERNEL: ctypes.CDLL | None = None
_REASON: str | None = None
_TRIED = False


def compiler() -> str | None:
    """The C compiler the kernel is built with: ``$CC``, else ``cc``, else ``gcc`` on PATH (None: none)."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc) or (cc if Path(cc).is_file() else None)
    return shutil.which("cc") or shutil.which("gcc")


def cache_dir() -> Path:
    """Where compiled kernels are kept (see the module notes)."""
    if os.environ.get("COSIM_CACHE_DIR"):
        return Path(os.environ["COSIM_CACHE_DIR"]) / "fastloop"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cosim" / "fastloop"


def _build(cc: str, folder: Path) -> Path:
    source = SOURCE.read_bytes()
    digest = hashlib.sha256(b"\0".join([source, cc.encode(), " ".join(CFLAGS).encode(),
                                        platform.machine().encode(), sys.platform.encode()])).hexdigest()[:20]
    target = folder / f"fastloop-{digest}.so"
    if target.is_file():
        return target
    folder.mkdir(parents=True, exist_ok=True)
    fd, scratch = tempfile.mkstemp(prefix="fastloop-", suffix=".so.part", dir=folder)
    os.close(fd)
    try:
        proc = subprocess.run([cc, *CFLAGS, str(SOURCE), "-o", scratch], capture_output=True, text=True,
                              timeout=120)
        if proc.returncode != 0:
            raise RuntimeError(f"{Path(cc).name} failed on {SOURCE.name}: {one_line(proc.stderr or proc.stdout)}")
        os.replace(scratch, target)  # atomic: parallel processes may build the same kernel
    finally:
        if os.path.exists(scratch):
            os.unlink(scratch)
    return target


def kernel() -> ctypes.CDLL | None:
    """The loaded kernel, compiled on first use (cached); None if it cannot be built (:func:`unavailable_reason`)."""
    global _KERNEL, _REASON, _TRIED
    if _TRIED:
        return _KERNEL
    _TRIED = True
    cc = compiler()
    if cc is None:
        _REASON = "no C compiler ($CC, cc or gcc) on PATH"
        return None
    try:
        try:
            path = _build(cc, cache_dir())
        except OSError:  # cache folder not writable: build for this process only
            path = _build(cc, Path(tempfile.mkdtemp(prefix="cosim_fastloop_")))
        lib = ctypes.CDLL(str(path))  # CDLL: the GIL is released while the kernel runs
        lib.fastloop_abi.restype = ctypes.c_int64
        if lib.fastloop_abi() != ABI:
            raise RuntimeError(f"{path} has kernel ABI {lib.fastloop_abi()}, expected {ABI}")
        lib.fastloop_run.argtypes = [ctypes.POINTER(_Plan), ctypes.c_int64, ctypes.c_int64]
        lib.fastloop_run.restype = ctypes.c_int64
    except (OSError, RuntimeError, subprocess.SubprocessError) as exc:
        _REASON = f"the compiled loop is not available: {one_line(exc)}"
        return None
    _KERNEL = lib
    return lib


def unavailable_reason() -> str | None:
    """Why :func:`kernel` returned None (None if it did not, or was not tried yet)."""
    return _REASON


# --- what the kernel can run -----------------------------------------------------------------------

_BLOCK_CLASSES = {Fmi2Simulator: ValueBlock, Fmi3Simulator: Fmi3ValueBlock}


def why_not_compiled(stages: Sequence["_Stage"], observers: Sequence["Observer"]) -> str | None:
    """Why these stages and observers need the Python loop; None if the kernel can run them.

    The kernel runs FMI 2.0 and 3.0 simulators of the master's own adapters whose step and value blocks are
    the adapters' (nothing replaced on the instance), and observers that describe their rows
    (:meth:`~cosim.master.observers.Observer.sample_layout`).
    """
    for st in stages:
        sim = st.sim
        cls = type(sim)
        if cls not in _BLOCK_CLASSES:
            return f"component '{st.name}' is a {cls.__name__}, which the compiled loop does not run"
        if sim.handle is None or "do_step" in vars(sim) or getattr(st.do_step, "__func__", None) is not cls.do_step:
            return f"component '{st.name}' has a step of its own"
        for block in (*st.writes, *st.reads):
            if type(block) is not _BLOCK_CLASSES[cls] or block.values.dtype.str[1:] not in ("f8", "i4", "b1"):
                return f"component '{st.name}' moves {block.type} values the compiled loop does not handle"
    for obs in observers:
        if obs.sample_layout() is None:
            return f"observer {type(obs).__name__} records in Python"
    return None


def _address(fn) -> int:
    return ctypes.cast(fn, ctypes.c_void_p).value


def _kind(src: np.ndarray, dst_dtype: np.dtype) -> int:
    return _MOVE_KINDS[(src.dtype.str[1:], np.dtype(dst_dtype).str[1:])]


def _runs(items: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
    """Merge ``(src, dst, n, kind)`` element moves whose sources and destinations continue each other."""
    out: list[list[int]] = []
    for src, dst, n, kind in items:
        if out:
            last = out[-1]
            size_src = {0: 8, 1: 4, 2: 1, 3: 4, 4: 1, 5: 4, 6: 1}[kind]
            size_dst = {0: 8, 1: 4, 2: 1, 3: 1, 4: 4, 5: 8, 6: 8}[kind]
            if (last[3] == kind and last[0] + last[2] * size_src == src and last[1] + last[2] * size_dst == dst):
                last[2] += n
                continue
        out.append([src, dst, n, kind])
    return [tuple(m) for m in out]


def _moves(items: list[tuple[int, int, int, int]], struct=_Move):
    merged = _runs(items)
    array = (struct * max(1, len(merged)))()
    for i, (src, dst, n, kind) in enumerate(merged):
        array[i] = struct(src, dst, n, kind)
    return array, len(merged)


def _blocks(blocks: Sequence[ValueBlock], getter: bool):
    array = (_Block * max(1, len(blocks)))()
    for i, b in enumerate(blocks):
        array[i] = _Block(_address(b.get_fn if getter else b.set_fn), ctypes.addressof(b.vr),
                          ctypes.addressof(b.buf), b.n)
    return array


class CompiledLoop:
    """One execution's plan as C structs, run chunk by chunk in the kernel.

    Parameters
    ----------
    lib : ctypes.CDLL
        From :func:`kernel`.
    algorithm : FixedStepAlgorithm
        Set up (:meth:`~cosim.master.algorithm.FixedStepAlgorithm.setup`) and initialized.
    board : ValueBoard
    observers : sequence of Observer
        Started, with sample 0 recorded; :func:`why_not_compiled` said yes.
    start_time : float
    n_steps : int

    Notes
    -----
    While the loop exists the simulators stamp log messages with the kernel's copy of their time;
    :meth:`close` gives it back to them and adds the kernel's FMU time to the algorithm's stages.
    """

    def __init__(self, lib: ctypes.CDLL, algorithm: "FixedStepAlgorithm", board: "ValueBoard",
                 observers: Sequence["Observer"], start_time: float, n_steps: int) -> None:
        self._run = lib.fastloop_run
        self._stages = list(algorithm.stages)
        self._keep: list[object] = []  # the ctypes arrays the structs point into
        cstages = (_CStage * max(1, len(self._stages)))()
        for i, st in enumerate(self._stages):
            sim = st.sim
            gather = []
            for src, dst in st.copies:
                gather.append((src.ctypes.data, dst.ctypes.data, len(src), _kind(src, dst.dtype)))
            for src, index, dst in st.picks:
                for j, at in enumerate(index.tolist()):
                    gather.append((src.ctypes.data + at * src.itemsize, dst.ctypes.data + j * dst.itemsize, 1,
                                   _kind(src, dst.dtype)))
            publish = [(buf.ctypes.data, pub.ctypes.data, len(pub), _kind(buf, pub.dtype)) for pub, buf in st.publish]
            g, ng = _moves(gather)
            p, npub = _moves(publish)
            w, r = _blocks(st.writes, getter=False), _blocks(st.reads, getter=True)
            self._keep += [g, p, w, r]
            c = cstages[i]
            c.instance, c.do_step = sim.handle, _address(sim._do_step_fn)
            c.fmi, c.decimation = sim.FMI_VERSION, st.decimation
            c.gather, c.n_gather, c.publish, c.n_publish = g, ng, p, npub
            c.writes, c.n_writes, c.reads, c.n_reads = w, len(st.writes), r, len(st.reads)
            if sim.FMI_VERSION == 3:
                c.event_needed, c.terminate, c.early_return, c.last_successful_time = sim._step_outputs
            c.time = sim.time if sim.time is not None else start_time
        self._cstages = cstages
        plan = self._plan = _Plan()
        plan.stages, plan.n_stages = cstages, len(self._stages)
        plan.method = 1 if algorithm.method == "jacobi" else 0
        plan.n_steps, plan.start, plan.h, plan.timing = n_steps, start_time, algorithm.step_size, 1
        self._start, self._h = start_time, algorithm.step_size
        self._sinks = self._build_sinks(board, observers)
        self._sink_structs = (_Sink * max(1, len(self._sinks)))()
        for i, (_, moves, n_moves) in enumerate(self._sinks):
            self._sink_structs[i].moves, self._sink_structs[i].n_moves = moves, n_moves
        plan.sinks, plan.n_sinks = self._sink_structs, len(self._sinks)
        self._plan_ref = ctypes.byref(plan)
        stage_size = ctypes.sizeof(_CStage)
        time_offset = _CStage.time.offset
        for i, st in enumerate(self._stages):
            st.sim._clock = ctypes.c_double.from_address(ctypes.addressof(cstages) + i * stage_size + time_offset)

    def _build_sinks(self, board: "ValueBoard", observers: Sequence["Observer"]) -> list:
        now = ctypes.addressof(self._plan) + _Plan.now.offset
        sinks = []
        for obs in observers:
            layout = obs.sample_layout()
            if not layout:
                continue
            items = []
            for col, ref in enumerate(layout):
                if ref is None:
                    items.append((now, 8 * col, 1, 0))
                    continue
                key, i = board.locate(*ref)
                arr = board.arrays[key]
                items.append((arr.ctypes.data + i * arr.itemsize, 8 * col, 1, _kind(arr, np.float64)))
            moves, n = _moves(items, _RowMove)
            self._keep.append(moves)
            sinks.append((obs, moves, n))
        return sinks

    def run(self, k0: int, k1: int) -> tuple[int, SimulationError | None]:
        """Run macro steps ``k0`` .. at most ``k1 - 1`` (fewer where an observer's chunk ends).

        Returns
        -------
        (int, SimulationError or None)
            The macro steps completed in total (samples up to that index are recorded) and, if an FMU call
            failed in the next step, the error to raise.
        """
        first = k0 + 1
        for i, (obs, _, _) in enumerate(self._sinks):
            buf, row0, room = obs.window(first)
            if buf.dtype != np.float64 or buf.ndim != 2 or (buf.shape[1] > 1 and buf.strides[1] != 8):
                raise TypeError(f"{type(obs).__name__}.window must give a 2-D float64 array with contiguous rows")
            sink = self._sink_structs[i]
            sink.base, sink.row0, sink.stride = buf.ctypes.data, row0, buf.strides[0]
            k1 = min(k1, k0 + room)
        done = k0 + self._run(self._plan_ref, k0, k1)
        if done > k0:
            t = self._start + done * self._h
            for obs, _, _ in self._sinks:
                obs.recorded(done, t)
        if self._plan.fail_kind:
            return done, self._error()
        return done, None

    def _error(self) -> SimulationError:
        plan = self._plan
        st = self._stages[plan.fail_stage]
        sim = st.sim
        sim.time = self._cstages[plan.fail_stage].time
        kind, status = plan.fail_kind, int(plan.fail_status)
        if kind == _FAIL_SET:
            return sim.error(st.writes[plan.fail_block].set_call, status)
        if kind == _FAIL_GET:
            return sim.error(st.reads[plan.fail_block].get_call, status)
        if kind == _FAIL_STEP:
            return sim.error(f"fmi{sim.FMI_VERSION}DoStep", status, sim.time)
        return sim.stopped_error(sim.time)

    def close(self) -> None:
        """Give the simulators their time back and book the kernel's FMU time on the algorithm's stages."""
        for i, st in enumerate(self._stages):
            c = self._cstages[i]
            st.sim.time = c.time
            st.sim._clock = None
            st.fmu_time += c.fmu_seconds
            c.fmu_seconds = 0.0

