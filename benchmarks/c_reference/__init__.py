"""Plain-C loops of the engine's arithmetic, compiled with the system's C compiler when a benchmark runs: the
yardstick its rates are divided by (the ratio does not depend on how busy the machine is).

    ref = c_reference.load()            # None (and c_reference.why_not() says why) without a C compiler
    rec = c_reference.lugre(packed, "pd", threads=2)      # (5, N, n): y, u, q, q', z
    rec = c_reference.benchmark(batch, baseline, cp, threads=1)   # (2, N, n): y, u_0

lugre_loop.c and benchmark_loop.c say what they compute; both give the engine's bits (tests/unit/
test_c_reference.py). Flags: -O3 -march=native -fno-trapping-math, and -ffp-contract=off (GCC contracts a * b + c
into a fused multiply-add by default, which rounds once where the engine, compiled by numba, rounds twice).
"""
from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SOURCES = ("lugre_loop.c", "benchmark_loop.c")
FLAGS = ("-O3", "-march=native", "-fno-trapping-math", "-ffp-contract=off", "-shared", "-fPIC")

_lib: ctypes.CDLL | None = None
_why_not = ""
_lock = threading.Lock()


def compiler() -> str | None:
    """The C compiler: $CC, else cc, gcc or clang on PATH (None if there is none)."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def load() -> ctypes.CDLL | None:
    """The compiled loops (built once per process into a temporary directory), or None when they cannot be built
    (why_not() gives the reason)."""
    global _lib, _why_not
    with _lock:
        if _lib is not None or _why_not:
            return _lib
        cc = compiler()
        if cc is None:
            _why_not = "no C compiler (cc, gcc or clang) on PATH: the C reference rows are skipped"
            return None
        out = Path(tempfile.mkdtemp(prefix="hdd_c_reference_")) / "libreference.so"
        cmd = [cc, *FLAGS, *(str(HERE / s) for s in SOURCES), "-o", str(out), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            _why_not = f"{' '.join(cmd)} failed: {done.stderr.strip()[:400]}"
            return None
        lib = ctypes.CDLL(str(out))
        lib.lugre_loop.restype = ctypes.c_int
        lib.benchmark_loop.restype = ctypes.c_int
        _lib = lib
        return lib


def why_not() -> str:
    """Why load() gave None ("" when it did not)."""
    return _why_not


def _ptr(a: np.ndarray) -> ctypes.c_void_p:
    assert a.flags.c_contiguous
    return ctypes.c_void_p(a.ctypes.data)


def _in_threads(call, n_runs: int, threads: int) -> None:
    """call(lo, hi) on ``threads`` threads over contiguous shares of the runs (ctypes releases the GIL)."""
    bounds = np.linspace(0, n_runs, threads + 1).astype(int)
    results: list[int] = [0] * threads
    def work(j: int) -> None:
        results[j] = call(int(bounds[j]), int(bounds[j + 1]))
    workers = [threading.Thread(target=work, args=(j,)) for j in range(threads)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    if any(results):
        raise RuntimeError(f"the C reference refused the batch (codes {results})")


def lugre_parameters(packed) -> tuple[np.ndarray, np.ndarray]:
    """The (NPAR, N) parameter array of lugre_loop.c and the (N, 3 (L - 1)) centres, from engine.packing's
    PackedRuns (the same numbers the engine's loop reads)."""
    from hdd_controller_pkg import kernels as ck
    from hdd_plant_pkg import kernels as pk

    pp, cp = packed.plant_parameters, packed.controller_parameters
    if np.any(pp[pk.P_W_KIND] != 0):
        raise ValueError("the C reference has no input disturbance (input_disturbance.kind none only)")
    if np.any(cp[:, ck.C_REF_KIND] != 0) or np.any(cp[:, ck.C_AW] != 0):
        raise ValueError("the C reference has a step reference and anti_windup none only")
    rows = [pp[r] for r in (pk.P_TE, pk.P_SUBSTEPS, pk.P_S0, pk.P_S1, pk.P_S2, pk.P_FC, pk.P_FS_FC, pk.P_INV_VS,
                            pk.P_INV_M, pk.P_U_MAX, pk.P_WOUT_AMP, pk.P_WOUT_T, pk.P_WOUT_W)]
    rows += [cp[:, c] for c in (ck.C_TE, ck.C_U_MAX, ck.C_REF_TARGET, ck.C_REF_STEP_TIME, ck.C_POLE, ck.C_KP,
                                ck.C_KD, ck.C_OFFSET_DECAY, ck.C_ALPHA1, ck.C_RISE_GAIN, ck.C_ALPHA2, ck.C_BETA1,
                                ck.C_NN_ENABLED, ck.C_NN_K, ck.C_NN_KAPPA, ck.C_SQ, ck.C_SV, ck.C_SA,
                                ck.C_INV_TWO_W2)]
    centres = np.ascontiguousarray(cp[:, ck.C_CENTRES:ck.C_CENTRES + 3 * max(packed.nn_size - 1, 0)])
    return np.ascontiguousarray(np.array(rows)), centres


def lugre(packed, law: str, threads: int = 1, out: np.ndarray | None = None) -> np.ndarray:
    """Run lugre_loop.c over every run of ``packed`` (engine.packing.PackedRuns of one law, "pd" or "rise_nn"):
    (5, N, n) records y, u, q, q', z (into ``out`` when given)."""
    lib = load()
    if lib is None:
        raise RuntimeError(why_not())
    par, centres = lugre_parameters(packed)
    noise = np.ascontiguousarray(packed.noise())
    N, n = packed.num_runs, packed.num_samples
    rec = np.empty((5, N, n)) if out is None else out
    code = {"pd": 0, "rise_nn": 1}[law]
    if code == 1 and np.any(par[25] == 0.0):
        raise ValueError("the C reference's RISE-NN needs nn.enabled")
    L = packed.nn_size if code == 1 else 0
    _in_threads(lambda lo, hi: lib.lugre_loop(code, ctypes.c_long(N), ctypes.c_long(n), ctypes.c_long(lo),
                                              ctypes.c_long(hi), ctypes.c_long(L), _ptr(par), _ptr(centres),
                                              _ptr(noise), _ptr(rec)), N, threads)
    return rec


def _sparse(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, values (count, N)) of the entries of (N, r, c) matrices that are nonzero in some run."""
    pattern = np.any(values != 0.0, axis=0)
    rows, cols = np.nonzero(pattern)  # row order
    return (rows.astype(np.int32), cols.astype(np.int32),
            np.ascontiguousarray(values[:, rows, cols].T))


def benchmark(batch, baseline, te: float, step_time: float, target: float, pitch: float,
              threads: int = 1, out: np.ndarray | None = None) -> np.ndarray:
    """Run benchmark_loop.c over every run of ``batch`` (hdd_plant_pkg.benchmark.plant.BenchmarkBatch, its state
    at rest) with the baseline controller ``baseline`` (a StateSpace): (2, N, n) records y and u_0."""
    lib = load()
    if lib is None:
        raise RuntimeError(why_not())
    N, n, m = batch.source.shape[0], batch.output.shape[1], batch.num_inputs
    nx = batch.A.shape[1]
    ar, ac, av = _sparse(batch.A)
    br, bc, bv = _sparse(batch.B)
    _, cc, cv = _sparse(batch.Cy[:, :1, :])
    Ab, Bb, Cb, Db = (np.ascontiguousarray(a) for a in (baseline.A, baseline.B, baseline.C, baseline.D))
    output, force = np.ascontiguousarray(batch.output), np.ascontiguousarray(batch.force)
    source = np.ascontiguousarray(batch.source, dtype=np.int64)
    rec = np.empty((2, N, n)) if out is None else out
    c_int, c_long, c_double = ctypes.c_int, ctypes.c_long, ctypes.c_double
    _in_threads(lambda lo, hi: lib.benchmark_loop(
        c_long(N), c_long(n), c_long(lo), c_long(hi), c_int(nx), c_int(m), c_int(baseline.num_states),
        c_int(len(ar)), _ptr(ar), _ptr(ac), _ptr(av), c_int(len(br)), _ptr(br), _ptr(bc), _ptr(bv),
        c_int(len(cc)), _ptr(cc), _ptr(cv), _ptr(Ab), _ptr(Bb), _ptr(Cb), _ptr(Db), c_double(te),
        c_double(step_time), c_double(target), c_double(pitch), _ptr(output), _ptr(force), _ptr(source), _ptr(rec)), N, threads)
    return rec
