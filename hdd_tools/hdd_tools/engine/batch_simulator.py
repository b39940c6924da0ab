"""Many runs of the lock-step loop at once: numpy vectorised over runs (N runs x 1 state per step).

Same equations, in the same floating-point order, as plant.py / lugre.py / controllers.py (RK4 with the same
sub-steps, noise drawn per run from its seed exactly as MeasurementNoise does), so each row equals a single run of
:func:`hdd_tools.engine.simulator.simulate`. Everything that depends only on time (reference, NN features sigma_k,
disturbances) is computed once per distinct parameter set with the scalar code itself; the per-step work is
elementwise numpy arithmetic (IEEE-identical to the scalar Python arithmetic) plus np.exp (libm's exp on this
machine: no AVX-512, so bit-identical to math.exp) and the NN dot products through np.vecdot (per run the same
ddot kernel as ``w @ sigma``). Measured: equal to single runs to the last bit (the tests require 1e-9 relative,
and bit-identity wherever np.exp is libm's exp).

    from hdd_tools.engine.batch_simulator import simulate_batch
    runs = [build_run_config("step", "pd", overrides=[f"noise.seed:={s}"]).physics() for s in range(1000)]
    bt = simulate_batch(runs)          # bt.y.shape == (1000, 400)

How it is fast (benchmarks/bench_batch.py measures it):

* runs are simulated in chunks of ``chunk`` runs (default 8192, 4096 for RISE-NN: the fixed ~1 us of a numpy call
  is spread over many runs while a chunk's buffers stay in L2/L3), each chunk of one controller kind (PD, RISE,
  RISE-NN: no np.where in the loop; mixed batches are simulated sorted by kind and put back in order);
* every numpy call writes into a preallocated buffer (``out=``); constants equal over a chunk are 0-d arrays (the
  cheapest operand); the RK4 stages keep their rows in one array so that equal operations on adjacent rows
  ((z, |v|) * s0, (z', v) * (s1, s2), 2 K2 and 2 K3) are one call; all views are made once per chunk;
* every series is written straight into its (samples, runs) record: the RK4 result of sample k is the state record
  of sample k+1, F_hat_(k+1) goes into nn_output[k+1], the friction is the first RK4 stage's; the series are
  returned as (runs, samples) transposed views of those records (Fortran-ordered), no transposing copies;
* the NN's outer product sigma e2 is a contiguous e2-repeated x sigma-tiled product while sigma stays the same;
* the noise generators are seeded with a vectorised SeedSequence + PCG64 seeding (checked against numpy's for the
  first seed, else numpy's own), the draws transposed into the record in blocks of 256 runs;
* ``workers`` > 1 splits the chunks over forked processes writing into one shared-memory set of records (no
  result pickling), when each gets at least MIN_RUNS_PER_WORKER runs.

Restrictions: every run of a batch has the same sample_time, substeps and number of samples; RISE-NN runs share
nn.neurons (one (N, L+1) weight array). PD and RISE-NN runs may be mixed. No run-time parameter changes.
"""
from __future__ import annotations

import math
import mmap
import os
import signal
import traceback
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg.controllers import PdController, RiseNnController, make_controller
from hdd_plant_pkg import parameters as plant_parameters
from hdd_plant_pkg.plant import make_plant

RunValues = tuple[Mapping[str, object], Mapping[str, object]]

# Runs per chunk. Per numpy call the fixed cost (~1 us) is amortised over the chunk, while the ~50 (N,) buffers
# (and a RISE-NN chunk's three (N, L+1) weight arrays) should stay in cache. Best of 1024..16384 here
# (benchmarks/bench_batch.py --chunks): 8192 for PD (2.83M samples/s vs 2.45M at 4096 and 2.52M at 16384) and
# 3072-4096 for RISE-NN (1.77M vs 1.71M at 6144 and 1.70M at 8192).
DEFAULT_CHUNK = 8192  # PD and RISE with the NN off
DEFAULT_CHUNK_NN = 4096  # RISE-NN

# workers > 1 forks only when every worker gets at least this many runs: below it the smaller chunks cost nearly
# as much per numpy call as whole ones, and the fork, the shared-memory page faults and the two processes sharing
# L3 and memory bandwidth eat the gain (measured: 1000 runs ran slower with 2 workers, 8192 runs 1.6x faster).
MIN_RUNS_PER_WORKER = 2048

_PD, _RISE, _NN = 0, 1, 2  # chunk kinds: PD, RISE with the NN off, RISE-NN


@dataclass(slots=True)
class BatchTrajectory:
    """N runs, n samples: every series has shape (N, n) (row i = run i, like Trajectory of run i).

    The series are transposed views of (n, N) records (Fortran-ordered); np.ascontiguousarray gives a C copy."""

    controller_type: list[str]
    sample_time: float
    t: np.ndarray  # (n,)
    y: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    z: np.ndarray
    friction: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    noise: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    qd: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    mu: np.ndarray
    nn_output: np.ndarray
    weight_norm: np.ndarray
    saturated: np.ndarray
    final_weights: np.ndarray  # (N, L+1): W_n after the last sample (zeros for PD runs, (N, 0) if no RISE run)
    weights: np.ndarray | None  # (N, n, L+1) W_k per sample when keep_weights=True
    diverged_at: np.ndarray  # (N,) first sample whose y is not finite (a single run raises there), -1 if none

    @property
    def num_runs(self) -> int:
        return self.y.shape[0]


def _groups(keys: list[Hashable]) -> tuple[list[int], np.ndarray]:
    """(index of the first run of each distinct key, group index of every run)."""
    seen: dict[Hashable, int] = {}
    first: list[int] = []
    idx = np.empty(len(keys), dtype=np.intp)
    for i, key in enumerate(keys):
        g = seen.get(key)
        if g is None:
            g = seen[key] = len(first)
            first.append(i)
        idx[i] = g
    return first, idx


def _distinct(objs: list) -> tuple[list, np.ndarray]:
    """(distinct objects by identity, index of every entry's object among them)."""
    seen: dict[int, int] = {}
    first: list = []
    idx = np.empty(len(objs), dtype=np.intp)
    for i, obj in enumerate(objs):
        g = seen.get(id(obj))
        if g is None:
            g = seen[id(obj)] = len(first)
            first.append(obj)
        idx[i] = g
    return first, idx


# ----------------------------------------------------------------------------- noise: PCG64 seeding, vectorised
# numpy's SeedSequence (O'Neill's seed_seq hash, uint32 arithmetic) and PCG64's seeding, for seeds < 2**32 (one
# entropy word), over all runs at once: numpy's own costs ~25 us per generator, as much as 60 samples of a run.
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R, _M32 = 0xCA01F9DD, 0x4973F715, 0xFFFFFFFF
_PCG_MULT, _M128 = 0x2360ED051FC65DA44385DF649FCCF645, (1 << 128) - 1


def _seed_sequence_words(seeds: np.ndarray) -> np.ndarray:
    """SeedSequence(seed).generate_state(8, np.uint32) for every seed < 2**32: (8, N) uint32."""
    hc = _INIT_A

    def hashmix(value: np.ndarray) -> np.ndarray:
        nonlocal hc
        value = value ^ np.uint32(hc)
        hc = (hc * _MULT_A) & _M32
        value = value * np.uint32(hc)
        return value ^ (value >> np.uint32(16))

    def mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
        return r ^ (r >> np.uint32(16))

    zero = np.zeros(seeds.shape, dtype=np.uint32)
    pool = [hashmix(seeds.astype(np.uint32)), hashmix(zero), hashmix(zero), hashmix(zero)]
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                pool[i_dst] = mix(pool[i_dst], hashmix(pool[i_src]))
    words = np.empty((8, seeds.shape[0]), dtype=np.uint32)
    hb = _INIT_B
    for i in range(8):
        val = pool[i % 4] ^ np.uint32(hb)
        hb = (hb * _MULT_B) & _M32
        val = val * np.uint32(hb)
        words[i] = val ^ (val >> np.uint32(16))
    return words


def _pcg64_state(s: int, i: int) -> dict:
    inc = ((i << 1) | 1) & _M128
    # pcg_setseq_128_srandom_r: state 0, step (-> inc), + seed, step
    state = ((inc + s) * _PCG_MULT + inc) & _M128
    return {"bit_generator": "PCG64", "state": {"state": state, "inc": inc}, "has_uint32": 0, "uinteger": 0}


def pcg64_states(seeds: Sequence[int]) -> list[dict]:
    """``np.random.PCG64(seed).state`` for every seed (vectorised below 2**32, numpy's own above)."""
    out: list[dict | None] = [None] * len(seeds)
    small = [j for j, s in enumerate(seeds) if 0 <= s < 2 ** 32]
    if small:
        w = _seed_sequence_words(np.array([seeds[j] for j in small], dtype=np.uint64)).astype(np.uint64)
        u64 = w[0::2] | (w[1::2] << np.uint64(32))  # little-endian pairs -> generate_state(4, np.uint64)
        for j, (a, b, c, d) in zip(small, u64.T.tolist()):
            out[j] = _pcg64_state((a << 64) | b, (c << 64) | d)
        probe = small[0]
        if out[probe] != np.random.PCG64(seeds[probe]).state:  # numpy changed its seeding: use numpy's own
            small = []
    done = set(small)
    return [out[j] if j in done else np.random.PCG64(s).state for j, s in enumerate(seeds)]  # type: ignore[misc]


# ------------------------------------------------------------------------------------------- parameter sets
def _key(values: Mapping[str, object], skip: str = "") -> tuple:
    # Values are str/float/int/bool; equal numbers (1 == 1.0) build the same plant or controller.
    if skip in values:
        values = dict(values)
        del values[skip]  # type: ignore[attr-defined]
    return tuple(values.items())


def _build_plants(values: list[Mapping[str, object]]) -> tuple[list, list[int]]:
    """One validated VcmPlant per distinct parameter set (the noise seed apart) and every run's seed."""
    spec = next(s for s in plant_parameters.PARAMETERS if s.name == "noise.seed")
    cache: dict[tuple, object] = {}
    plants, seeds = [], []
    for vals in values:
        seed = vals.get("noise.seed", spec.default)
        if type(seed) is not int or seed < 0:  # noqa: E721 - the exact type: bool is no seed
            reason = spec.check(seed)
            if reason:
                raise ValueError(reason)
        key = _key(vals, "noise.seed")
        plant = cache.get(key)
        if plant is None:
            plant = cache[key] = make_plant(vals)
        plants.append(plant)
        seeds.append(int(seed))  # type: ignore[call-overload]
    return plants, seeds


def _build_controllers(values: list[Mapping[str, object]]) -> list:
    cache: dict[tuple, object] = {}
    by_id: dict[int, object] = {}  # the same dict object for many runs (ids are unique while `values` lives)
    out = []
    for vals in values:
        ctrl = by_id.get(id(vals))
        if ctrl is None:
            key = _key(vals)
            ctrl = cache.get(key)
            if ctrl is None:
                ctrl = cache[key] = make_controller(vals)
            by_id[id(vals)] = ctrl
        out.append(ctrl)
    return out


# ------------------------------------------------------------------------------------------------- the plan
@dataclass
class _Plan:
    """Everything a chunk needs, per run in internal order (runs sorted by kind) or per time-table group."""

    n: int
    N: int
    te: float
    substeps: int
    size: int
    kind: np.ndarray  # (N,) _PD / _RISE / _NN
    consts: dict[str, np.ndarray]  # (N,) float per name
    seeds: list[int]
    stds: np.ndarray
    w_in_stage: np.ndarray | None  # (G, n, substeps, 3) or None when w_in = 0 for every run
    w_in_idx: np.ndarray
    w_in_meas: np.ndarray  # (G, n)
    w_out_tab: np.ndarray  # (G, n)
    w_out_idx: np.ndarray
    ref_tab: np.ndarray  # (G, n, 3)
    sigma_tab: np.ndarray  # (G, n, L)
    ref_idx: np.ndarray


@dataclass
class _Records:
    """(n, N) records of every series (internal run order); state rows (v, z, q)."""

    state: np.ndarray  # (n, 3, N)
    y: np.ndarray
    noise: np.ndarray
    friction: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    qd: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    mu: np.ndarray
    nn_output: np.ndarray
    weight_norm: np.ndarray
    saturated: np.ndarray
    final_w: np.ndarray  # (N, L)
    weights: np.ndarray | None  # (n, N, L)


def _alloc_records(n: int, N: int, size: int, keep_weights: bool, shared: bool) -> _Records:
    f8 = np.dtype(float).itemsize
    shapes: list[tuple[str, tuple[int, ...], type]] = [("state", (n, 3, N), float)]
    shapes += [(name, (n, N), float) for name in ("y", "noise", "friction", "w_in", "w_out", "u", "u_raw", "qd",
                                                    "e1", "e2", "mu", "nn_output", "weight_norm")]
    shapes += [("final_w", (N, size), float), ("saturated", (n, N), bool)]
    if keep_weights:
        shapes.append(("weights", (n, N, size), float))
    arrays: dict[str, np.ndarray | None] = {"weights": None}
    if shared:
        # One anonymous MAP_SHARED mapping (zero-filled) that forked workers write into.
        nbytes = [int(np.prod(s)) * (f8 if t is float else 1) for _, s, t in shapes]
        offsets = np.cumsum([0] + [-(-b // 64) * 64 for b in nbytes])
        buf = mmap.mmap(-1, max(int(offsets[-1]), 1))
        for (name, shape, typ), off in zip(shapes, offsets[:-1]):
            arrays[name] = np.frombuffer(buf, dtype=typ, count=int(np.prod(shape)), offset=int(off)).reshape(shape)
    else:
        zeroed = {"e2", "nn_output", "weight_norm", "final_w", "weights"}  # PD runs leave them 0 (calloc: no cost)
        for name, shape, typ in shapes:
            arrays[name] = (np.zeros if name in zeroed else np.empty)(shape, dtype=typ)
    return _Records(**arrays)  # type: ignore[arg-type]


def _plan(runs: Sequence[RunValues], num_samples: int | None) -> tuple[_Plan, list, np.ndarray | None]:
    """(plan in internal order, controllers in input order, order: internal column -> run, None if identity)."""
    plants, seeds = _build_plants([p for p, _ in runs])
    ctrls = _build_controllers([c for _, c in runs])
    te = plants[0].sample_time
    substeps = plants[0].substeps
    for i, (pl, ct) in enumerate(zip(plants, ctrls)):
        if pl.sample_time != te or ct.sample_time != te:
            raise ValueError(f"run {i}: every run of a batch needs the same sample_time ({te!r} s)")
        if pl.substeps != substeps:
            raise ValueError(f"run {i}: every run of a batch needs the same substeps ({substeps})")
    if num_samples is None:
        counts = {int(p.get("num_samples", 400)) for p, _ in runs}  # type: ignore[call-overload]
        if len(counts) != 1:
            raise ValueError(f"runs have different num_samples {sorted(counts)}: pass num_samples")
        num_samples = counts.pop()
    n = int(num_samples)
    if n < 1:
        raise ValueError(f"num_samples must be >= 1, got {n}")

    rise_ctrls = [c for c in ctrls if isinstance(c, RiseNnController)]
    size = rise_ctrls[0].nn.network.size if rise_ctrls else 0
    if any(c.nn.network.size != size for c in rise_ctrls):
        raise ValueError("every RISE-NN run of a batch needs the same nn.neurons")
    kind = np.array([_PD if isinstance(c, PdController) else (_NN if c.nn_enabled else _RISE) for c in ctrls],
                    dtype=np.int8)
    order = None
    if np.any(kind[1:] < kind[:-1]):  # mixed and interleaved: simulate sorted by kind, un-permute at the end
        order = np.argsort(kind, kind="stable")
        plants = [plants[i] for i in order]
        ctrls_int = [ctrls[i] for i in order]
        seeds = [seeds[i] for i in order]
        kind = kind[order]
    else:
        ctrls_int = ctrls

    # Per distinct plant / controller object (runs share them: _build_* cache them), then indexed per run.
    up, p_inv = _distinct(plants)
    uc, c_inv = _distinct(ctrls_int)
    lgs = [p.friction for p in up]
    rise = [c if isinstance(c, RiseNnController) else None for c in uc]
    pd = [c if isinstance(c, PdController) else None for c in uc]
    pcol = lambda vals: np.array(vals, dtype=float)[p_inv]  # noqa: E731
    ccol = lambda vals: np.array(vals, dtype=float)[c_inv]  # noqa: E731
    consts = {
        # plant (the RK4 right-hand side's own precomputed forms: fs - fc, 1/vs, 1/M)
        "s0": pcol([lg.sigma0 for lg in lgs]), "s1": pcol([lg.sigma1 for lg in lgs]),
        "s2": pcol([lg.sigma2 for lg in lgs]), "fc": pcol([lg.fc for lg in lgs]),
        "fs_fc": pcol([lg.fs - lg.fc for lg in lgs]), "inv_vs": pcol([1.0 / lg.vs for lg in lgs]),
        "vs": pcol([lg.vs for lg in lgs]), "inv_mass": pcol([1.0 / p.mass for p in up]),
        "u_max_p": pcol([p.u_max for p in up]),
        # controller
        "u_max_c": ccol([c.u_max for c in uc]), "pole": ccol([c.derivative.pole for c in uc]),
        "one_m_pole": ccol([1.0 - c.derivative.pole for c in uc]),
        "te_d": ccol([c.derivative.sample_time for c in uc]),
        "kp": ccol([c.pd.kp if c else 0.0 for c in pd]), "kd": ccol([c.pd.kd if c else 0.0 for c in pd]),
        "alpha1": ccol([c.alpha1 if c else 0.0 for c in rise]),
        "gain": ccol([c.rise.ks + 1.0 if c else 0.0 for c in rise]),
        "gain_a2": ccol([(c.rise.ks + 1.0) * c.rise.alpha2 if c else 0.0 for c in rise]),
        "beta1": ccol([c.rise.beta1 if c else 0.0 for c in rise]),
        "te_rise": ccol([c.rise.sample_time if c else 0.0 for c in rise]),
        "te_nn": ccol([c.nn.sample_time if c else 0.0 for c in rise]),
        "te_k": ccol([c.nn.sample_time * c.nn.gain if c else 0.0 for c in rise]),
        "kappa": ccol([c.nn.kappa if c else 0.0 for c in rise]),
    }

    # --- time-only tables, one row per distinct disturbance / reference (the scalar code itself) ----------------
    h = te / substeps
    half = 0.5 * h
    t0s = [k * te for k in range(n)]  # stage times exactly as VcmPlant.advance forms them
    w_in_first, w_in_idx = _groups([p.w_in for p in up])
    w_in_stage = np.zeros((len(w_in_first), n, substeps, 3))  # at t, t + half, t + h of each sub-step
    w_in_meas = np.zeros((len(w_in_first), n))
    for g, i in enumerate(w_in_first):
        w = up[i].w_in
        for k, t0 in enumerate(t0s):
            w_in_meas[g, k] = w(t0)
            for j in range(substeps):
                t = t0 + j * h
                w_in_stage[g, k, j] = (w(t), w(t + half), w(t + h))
    w_out_first, w_out_idx = _groups([p.w_out for p in up])
    w_out_tab = np.array([[up[i].w_out(t0) for t0 in t0s] for i in w_out_first])

    def ref_key(c: PdController | RiseNnController) -> Hashable:
        if isinstance(c, RiseNnController):
            net = c.nn.network
            return (c.reference, net.centres.tobytes(), net.width, c.nn.scales)
        return (c.reference,)

    ref_first, ref_idx = _groups([ref_key(c) for c in uc])
    ref_tab = np.zeros((len(ref_first), n, 3))
    sigma_tab = np.zeros((len(ref_first), n, size))
    for g, i in enumerate(ref_first):
        c = uc[i]
        for k in range(n):
            r = c.reference(k * c.sample_time)
            ref_tab[g, k] = r
            if isinstance(c, RiseNnController):
                sigma_tab[g, k] = c.nn.network.features(c.nn.inputs(*r))
    w_in_idx, w_out_idx, ref_idx = w_in_idx[p_inv], w_out_idx[p_inv], ref_idx[c_inv]
    stds = pcol([p.noise.std for p in up])

    plan = _Plan(n, len(runs), te, substeps, size, kind, consts, seeds, stds,
                 w_in_stage if np.any(w_in_stage) else None, w_in_idx, w_in_meas, w_out_tab, w_out_idx,
                 ref_tab, sigma_tab, ref_idx)
    return plan, ctrls, order


# ------------------------------------------------------------------------------------------------ one chunk
_NOISE_RUNS, _NOISE_SAMPLES = 256, 8192  # noise drawn in blocks of runs x samples


def _fill_noise(P: _Plan, R: _Records, a: int, b: int) -> None:
    """R.noise[:, a:b] = MeasurementNoise(std, seed)(k) of every run (one PCG64 stream per run, drawn in order)."""
    n = P.n
    std = P.stds[a:b]
    out = R.noise[:, a:b]
    drawn = np.flatnonzero(std != 0.0)
    if drawn.size < b - a:
        out[...] = 0.0  # std = 0: noise 0.0 without drawing, as MeasurementNoise does
    if not drawn.size:
        return
    states = pcg64_states([P.seeds[a + j] for j in drawn])
    bitgen = np.random.PCG64(0)
    gen = np.random.Generator(bitgen)
    # Drawing n values at once equals MeasurementNoise's blocks of 4096 drawn in sequence (the stream is the same).
    # Blocks of 256 runs x up to 8192 samples: the transposing copy into the (samples, runs) record stays in cache.
    nr = _NOISE_RUNS
    nb = min(n, _NOISE_SAMPLES)
    for r0 in range(0, drawn.size, nr):
        runs = drawn[r0:r0 + nr]
        cols = runs if runs[-1] - runs[0] + 1 != runs.size else slice(int(runs[0]), int(runs[-1]) + 1)
        scale = std[runs]
        scale = np.array(scale[0]) if np.all(scale == scale[0]) else scale[:, None]
        for k0 in range(0, n, nb):
            k1 = min(n, k0 + nb)
            buf = np.empty((runs.size, k1 - k0))
            for pos in range(runs.size):
                bitgen.state = states[r0 + pos]
                gen.standard_normal(out=buf[pos])
                if k1 < n:
                    states[r0 + pos] = bitgen.state
            np.multiply(buf, scale, out=buf)  # standard_normal(block) * std, as MeasurementNoise draws it
            out[k0:k1, cols] = buf.T


def _simulate_chunk(P: _Plan, R: _Records, a: int, b: int, keep_weights: bool) -> None:
    """Simulate runs a:b (internal order, one kind) into columns a:b of the records."""
    n, Nc, substeps, L = P.n, b - a, P.substeps, P.size
    kind = int(P.kind[a])
    mul, add, sub, div = np.multiply, np.add, np.subtract, np.divide
    neg, exp, absolute, sqrt = np.negative, np.exp, np.absolute, np.sqrt
    maximum, minimum, vecdot, copyto = np.maximum, np.minimum, np.vecdot, np.copyto

    def c(name: str, rows: int = 0) -> np.ndarray:
        """The chunk's constant: a 0-d array when uniform (the cheapest operand), else (Nc,) or (rows, Nc)."""
        v = P.consts[name][a:b]
        if np.all(v == v[0]) and np.all(np.signbit(v) == np.signbit(v[0])):
            return np.array(v[0])
        v = np.ascontiguousarray(v)
        return np.ascontiguousarray(np.broadcast_to(v, (rows, Nc))) if rows else v

    h = P.te / substeps
    half, sixth = np.array(0.5 * h), np.array(h / 6.0)
    h_arr, two, zero = np.array(h), np.array(2.0), np.array(0.0)
    inv_vs, fs_fc, fc, inv_mass = c("inv_vs"), c("fs_fc"), c("fc"), c("inv_mass")
    s0 = c("s0", 2)
    s12 = np.empty((2, Nc))
    s12[0], s12[1] = P.consts["s1"][a:b], P.consts["s2"][a:b]
    u_max_p, u_max_c = c("u_max_p"), c("u_max_c")
    neg_u_max_p, neg_u_max_c = np.array(np.negative(u_max_p)), np.array(np.negative(u_max_c))
    pole, one_m_pole, te_d = c("pole"), c("one_m_pole"), c("te_d")

    # --- time tables of this chunk: one group -> per-sample scalars, else per-run gathers
    wo_g = np.unique(P.w_out_idx[a:b])
    R.w_out[:, a:b] = P.w_out_tab[wo_g[0]][:, None] if wo_g.size == 1 else P.w_out_tab[P.w_out_idx[a:b]].T
    wi_g = np.unique(P.w_in_idx[a:b])
    R.w_in[:, a:b] = P.w_in_meas[wi_g[0]][:, None] if wi_g.size == 1 else P.w_in_meas[P.w_in_idx[a:b]].T
    w_stage = None if P.w_in_stage is None else (
        P.w_in_stage[wi_g[0]] if wi_g.size == 1 else P.w_in_stage[P.w_in_idx[a:b]])
    if w_stage is not None and wi_g.size == 1 and not np.any(w_stage):
        w_stage = None
    ref_g = np.unique(P.ref_idx[a:b])
    one_ref = ref_g.size == 1
    ref = P.ref_tab[ref_g[0]] if one_ref else P.ref_tab[P.ref_idx[a:b]].transpose(1, 2, 0)  # (n, 3[, Nc])
    R.qd[:, a:b] = ref[:, 0, None] if one_ref else ref[:, 0]
    qd_list = R.qd[:, a:b] if not one_ref else ref[:, 0].tolist()
    qdd_list = ref[:, 1].tolist() if one_ref else np.ascontiguousarray(ref[:, 1])
    sig_tab = P.sigma_tab[ref_g[0]] if one_ref else None  # (n, L), else gathered per sample
    ref_idx = P.ref_idx[a:b]

    _fill_noise(P, R, a, b)

    # --- record rows (views made once)
    XS = [R.state[k, :, a:b] for k in range(n)]
    Y, NO, WO = R.y[:, a:b], R.noise[:, a:b], R.w_out[:, a:b]
    U, URAW, E1, E2, MU, SAT = R.u[:, a:b], R.u_raw[:, a:b], R.e1[:, a:b], R.e2[:, a:b], R.mu[:, a:b], \
        R.saturated[:, a:b]
    NNO, WN, FR = R.nn_output[:, a:b], R.weight_norm[:, a:b], R.friction[:, a:b]
    XS[0][...] = 0.0  # (q, q_dot, z): all initial conditions at the origin

    # --- plant scratch: per RK4 stage s the rows B[s] = (v', z', v, z, |v|), so K_s = B[s, 0:3] are the
    # derivatives of (v, z, q), (v, z) = B[s, 2:4] the stage state, and equal operations on adjacent rows
    # ((z, |v|) * s0, (z', v) * (s1, s2)) are one call.
    B = np.empty((4, 5, Nc))
    K = [B[s, 0:3] for s in range(4)]
    KVZ = [B[s, 0:2] for s in range(4)]
    ST = [(B[s, 2:4], B[s, 2], B[s, 3], B[s, 4], B[s, 1], B[s, 0], B[s, 3:5], B[s, 1:3]) for s in range(4)]
    D = np.empty((2, 3, Nc))
    D0, D1 = D[0], D[1]
    K23 = B[1:3, 0:3]
    acc, XT = np.empty((3, Nc)), np.empty((3, Nc))
    XT_vz = XT[0:2]
    Rr, E, F = np.empty(Nc), np.empty(Nc), np.empty(Nc)
    T, Ub = np.empty((2, Nc)), np.empty((2, Nc))
    T0, T1, U0, U1 = T[0], T[1], Ub[0], Ub[1]
    u_held = np.empty(Nc)
    w_bufs = [np.empty(Nc) for _ in range(3)]

    def stage(st: tuple, w: np.ndarray, f_out: np.ndarray) -> None:
        _, v, z, av, zd, vd, z_av, zd_v = st  # (the (v, z) pair is for the stage state)
        # r = v (1/vs); z' = v - s0 |v| z / (fc + (fs-fc) exp(-r r)); F = s0 z + s1 z' + s2 v; v' = (w - F) / M
        # (IEEE + and * are commutative, so operand order inside one operation does not matter.)
        mul(v, inv_vs, Rr)
        neg(Rr, E)
        mul(E, Rr, E)
        exp(E, E)
        mul(E, fs_fc, E)
        add(E, fc, E)
        absolute(v, av)
        mul(z_av, s0, T)  # (s0 z, s0 |v|)
        mul(T1, z, T1)
        div(T1, E, T1)
        sub(v, T1, zd)
        mul(zd_v, s12, Ub)  # (s1 z', s2 v)
        add(T0, U0, f_out)
        add(f_out, U1, f_out)
        sub(w, f_out, vd)
        mul(vd, inv_mass, vd)

    # --- controller state
    deriv = np.zeros(Nc)
    e1d = np.empty(Nc)
    t1, t2 = np.empty(Nc), np.empty(Nc)
    if kind == _PD:
        kp, kd = c("kp"), c("kd")
    else:
        alpha1, gain, gain_a2, beta1, te_rise = c("alpha1"), c("gain"), c("gain_a2"), c("beta1"), c("te_rise")
        integral = np.zeros(Nc)
        e2_0 = np.empty(Nc)
        sgn = np.empty(Nc)
    if kind == _NN:
        te_nn = c("te_nn")
        te_k, kappa = c("te_k"), c("kappa")
        if te_k.ndim:
            te_k = te_k[:, None]
        if kappa.ndim:
            kappa = kappa[:, None]
        W = np.zeros((Nc, L))
        WT1, WT2 = np.empty((Nc, L)), np.empty((Nc, L))
        WT1_flat = WT1.reshape(-1)
        sig_tiled = None
        same_sig = np.zeros(n, dtype=bool)  # sigma_k bit for bit sigma_(k-1)
        if sig_tab is not None and n > 1:
            bits = sig_tab.view(np.int64)
            same_sig[1:] = np.all(bits[1:] == bits[:-1], axis=1)
        dot = np.empty(Nc)
        f_next = np.empty(Nc)
        WH = R.weights[:, a:b] if keep_weights else None  # type: ignore[index]

    for k in range(n):
        x = XS[k]
        yk, e1, muk, urk, uk = Y[k], E1[k], MU[k], URAW[k], U[k]
        # ----- measure(k): y = q + w_out + noise
        add(x[2], WO[k], yk)
        add(yk, NO[k], yk)
        # ----- controller update(k, y)
        sub(qd_list[k], yk, e1)
        if k > 0:  # FilteredDifference: pole v + (1 - pole) (y - y_prev) / Te
            sub(yk, Y[k - 1], t1)
            div(t1, te_d, t1)
            mul(pole, deriv, deriv)
            mul(one_m_pole, t1, t1)
            add(deriv, t1, deriv)
        sub(qdd_list[k], deriv, e1d)
        if kind == _PD:
            mul(kp, e1, t1)
            mul(kd, e1d, t2)
            add(t1, t2, t1)
            add(t1, zero, muk)  # + the PD offset (0 without a switch), as PdController adds it
            copyto(urk, muk)
        else:
            e2 = E2[k]
            mul(alpha1, e1, t1)
            add(e1d, t1, e2)
            if k == 0:
                copyto(e2_0, e2)
            sub(e2, e2_0, t1)
            mul(gain, t1, t1)
            add(t1, integral, muk)
            np.sign(e2, sgn)
            mul(beta1, sgn, sgn)
            mul(gain_a2, e2, t2)
            add(t2, sgn, t2)
            mul(te_rise, t2, t2)
            add(integral, t2, integral)
            if kind == _NN:
                fh = NNO[k]  # F_hat_k (0 at k = 0); F_hat_{k+1} = F_hat_k + Te W_k . sigma_k
                sig = sig_tab[k] if sig_tab is not None else P.sigma_tab[:, k][ref_idx]
                vecdot(W, sig, out=dot)
                mul(te_nn, dot, dot)
                add(fh, dot, NNO[k + 1] if k + 1 < n else f_next)
                vecdot(W, W, out=dot)
                sqrt(dot, WN[k])
                if WH is not None:
                    WH[k] = W
                # W + (Te K) (sigma e2 - kappa W), in place (the reported W_k was used above). The outer product
                # sigma e2: while sigma stays the same (a step after its start), e2 repeated times sigma tiled, both
                # contiguous; else einsum's 0 + e2_i sigma_j (-0.0 becomes +0.0 there, which W + ... never shows:
                # W is never -0.0, so W + (+-0) = W).
                if sig.ndim == 2:
                    mul(sig, e2[:, None], WT1)
                elif same_sig[k]:
                    if sig_tiled is None:
                        sig_tiled = np.tile(sig, Nc)
                    mul(np.repeat(e2, L), sig_tiled, WT1_flat)
                else:
                    sig_tiled = None
                    np.einsum("i,j->ij", e2, sig, out=WT1)
                mul(W, kappa, WT2)
                sub(WT1, WT2, WT1)
                mul(WT1, te_k, WT1)
                add(W, WT1, W)
                add(fh, muk, urk)  # u_raw = F_hat + mu
            else:
                add(muk, zero, urk)  # F_hat = 0 with the NN off
        # u = sat(u_raw, u_max) (max/min: NaN stays NaN, -0.0 stays -0.0 as u_max > 0), saturated flag
        maximum(urk, neg_u_max_c, out=uk)
        minimum(uk, u_max_c, out=uk)
        absolute(urk, t1)
        np.greater(t1, u_max_c, out=SAT[k])
        # ----- plant.advance(u): zero-order hold of sat(u, u_max), RK4 with `substeps` steps
        maximum(uk, neg_u_max_p, out=u_held)
        minimum(u_held, u_max_p, out=u_held)
        if w_stage is None:
            add(u_held, zero, w_bufs[0])  # u + w_in(t) with w_in = 0, as the plant adds it
            wa = wb = wc = w_bufs[0]
        x_next = XS[k + 1] if k + 1 < n else XT
        xin, xin_vz = x, x[0:2]
        for j in range(substeps):
            if w_stage is not None:
                wk = w_stage[k, j] if w_stage.ndim == 3 else w_stage[:, k, j].T
                wa, wb, wc = w_bufs
                add(u_held, wk[0], wa)
                add(u_held, wk[1], wb)
                add(u_held, wk[2], wc)
            copyto(ST[0][0], xin_vz)
            # Stage 1 of sub-step 0 evaluates LuGre at (v_k, z_k): that is the recorded friction of sample k.
            stage(ST[0], wa, FR[k] if j == 0 else F)
            for s, coef, w in ((1, half, wb), (2, half, wb), (3, h_arr, wc)):
                vz = ST[s][0]
                mul(KVZ[s - 1], coef, vz)
                add(vz, xin_vz, vz)
                stage(ST[s], w, F)
            # X + sixth (K1 + 2 K2 + 2 K3 + K4), left to right, all three states at once
            mul(K23, two, D)
            add(D0, K[0], acc)
            add(acc, D1, acc)
            add(acc, K[3], acc)
            mul(acc, sixth, acc)
            xout = x_next if j == substeps - 1 else XT
            add(xin, acc, xout)
            xin, xin_vz = XT, XT_vz
    if kind == _NN:
        R.final_w[a:b] = W


def _chunks(a: int, b: int, chunk: int) -> list[tuple[int, int]]:
    count = max(1, -(-(b - a) // chunk))
    edges = np.linspace(a, b, count + 1).round().astype(int)
    return [(int(x), int(y)) for x, y in zip(edges[:-1], edges[1:]) if y > x]


def _run_all(P: _Plan, R: _Records, jobs: list[tuple[int, int]], keep_weights: bool) -> None:
    for a, b in jobs:
        _simulate_chunk(P, R, a, b, keep_weights)


def _run_forked(P: _Plan, R: _Records, parts: list[list[tuple[int, int]]], keep_weights: bool) -> None:
    """parts[0] in this process, every other part in a forked child writing into the shared records."""
    children = []
    for part in parts[1:]:
        rfd, wfd = os.pipe()
        pid = os.fork()
        if pid == 0:  # child: compute, report an error (if any) through the pipe, never return
            code = 0
            try:
                os.close(rfd)
                _run_all(P, R, part, keep_weights)
            except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent
                code = 1
                try:
                    os.write(wfd, f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}".encode())
                except BaseException:  # noqa: BLE001
                    pass
            finally:
                os._exit(code)
        os.close(wfd)
        children.append((pid, rfd))
    ok = False
    try:
        _run_all(P, R, parts[0], keep_weights)
        ok = True
    finally:
        errors = []
        for pid, rfd in children:
            if not ok:  # this process failed (or was interrupted): the children's rows are of no use
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            with os.fdopen(rfd, "rb") as fh:
                msg = fh.read()
            _, status = os.waitpid(pid, 0)
            if status != 0:
                errors.append(msg.decode(errors="replace") if msg else f"worker exited with status {status}")
    if errors:
        raise RuntimeError("batch worker failed: " + errors[0])


def simulate_batch(runs: Sequence[RunValues], num_samples: int | None = None,
                   keep_weights: bool = False, workers: int = 1, chunk: int | None = None) -> BatchTrajectory:
    """Run every (plant_values, controller_values) of ``runs`` for ``num_samples`` (default: the runs' common
    plant num_samples) and return all trajectories; row i equals ``simulate(*runs[i], num_samples)``.

    ``chunk``: runs simulated together (default DEFAULT_CHUNK, DEFAULT_CHUNK_NN for RISE-NN runs); ``workers`` > 1 splits the runs over that many
    processes (this one and forked children writing into shared memory), each getting at least
    MIN_RUNS_PER_WORKER runs (fewer workers otherwise). Neither changes any value."""
    if not runs:
        raise ValueError("simulate_batch needs at least one run")
    if chunk is not None and int(chunk) < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    chunk = None if chunk is None else int(chunk)
    P, ctrls, order = _plan(runs, num_samples)
    N, n = P.N, P.n
    workers = max(1, min(int(workers), N // max(1, MIN_RUNS_PER_WORKER)))
    R = _alloc_records(n, N, P.size, keep_weights, shared=workers > 1)
    # Chunks of one kind each; the runs split into `workers` equal contiguous parts first.
    bounds = np.flatnonzero(np.diff(P.kind)) + 1
    segments = list(zip([0, *bounds.tolist()], [*bounds.tolist(), N]))
    edges = np.linspace(0, N, workers + 1).round().astype(int)
    parts = []
    for wa, wb in zip(edges[:-1], edges[1:]):
        part = []
        for sa, sb in segments:
            lo, hi = max(sa, wa), min(sb, wb)
            if hi > lo:
                size = chunk or (DEFAULT_CHUNK_NN if P.kind[sa] == _NN else DEFAULT_CHUNK)
                part += _chunks(int(lo), int(hi), size)
        parts.append(part)
    if workers > 1:
        _run_forked(P, R, parts, keep_weights)
    else:
        _run_all(P, R, parts[0], keep_weights)

    bad = ~np.isfinite(R.y)
    diverged = np.where(bad.any(axis=0), bad.argmax(axis=0), -1)
    series = {name: getattr(R, name) for name in ("y", "noise", "friction", "w_in", "w_out", "u", "u_raw", "qd",
                                                   "e1", "e2", "mu", "nn_output", "weight_norm", "saturated")}
    state, final_w, weights = R.state, R.final_w, R.weights
    if order is not None:  # back to the callers' run order
        pos = np.empty(N, dtype=np.intp)
        pos[order] = np.arange(N)
        series = {name: arr[:, pos] for name, arr in series.items()}
        state, final_w, diverged = state[:, :, pos], final_w[pos], diverged[pos]
        weights = None if weights is None else weights[:, pos]
    tr = {name: arr.T for name, arr in series.items()}
    return BatchTrajectory(
        [c.controller_type for c in ctrls], P.te, np.array([k * P.te for k in range(n)]), tr["y"],
        state[:, 2].T, state[:, 0].T, state[:, 1].T, tr["friction"], tr["w_in"], tr["w_out"], tr["noise"],
        tr["u"], tr["u_raw"], tr["qd"], tr["e1"], tr["e2"], tr["mu"], tr["nn_output"], tr["weight_norm"],
        tr["saturated"], final_w, None if weights is None else weights.transpose(1, 0, 2), diverged)
