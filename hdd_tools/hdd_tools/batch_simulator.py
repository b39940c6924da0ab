"""Many runs of the lock-step loop at once: numpy vectorised over runs (N runs x 1 state per step).

Same equations, in the same floating-point order, as plant.py / controllers.py (RK4 with the same sub-steps,
noise drawn per run from its seed exactly as MeasurementNoise does), so each row equals a single run of
:func:`hdd_tools.simulator.simulate`. Everything that depends only on time (reference, NN features sigma_k,
disturbances) is computed once per distinct parameter set with the scalar code itself; the per-step work is
elementwise numpy arithmetic (IEEE-identical to the scalar Python arithmetic) plus np.exp (libm's exp on this
machine: no AVX-512, so bit-identical to math.exp) and the NN dot products through batched matmul (the same
ddot kernel as ``w @ sigma``). Measured: equal to single runs to the last bit (the tests require 1e-9 relative,
and bit-identity wherever np.exp is libm's exp).

    from hdd_tools.batch_simulator import simulate_batch
    runs = [build_run_config("step", "pd", overrides=[f"noise.seed:={s}"]).physics() for s in range(1000)]
    bt = simulate_batch(runs)          # bt.y.shape == (1000, 400)

Restrictions: every run of a batch has the same sample_time, substeps and number of samples; RISE-NN runs share
nn.neurons (one (N, L+1) weight array). PD and RISE-NN runs may be mixed. No run-time parameter changes.
"""
from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg.controllers import PdController, RiseNnController, make_controller
from hdd_plant_pkg import parameters as plant_parameters
from hdd_plant_pkg.plant import make_plant

RunValues = tuple[Mapping[str, object], Mapping[str, object]]


@dataclass(slots=True)
class BatchTrajectory:
    """N runs, n samples: every series has shape (N, n) (row i = run i, like Trajectory of run i)."""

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


def _uniform(values: list[float]) -> float | np.ndarray:
    """A Python float when every run has the same value (cheaper broadcasting), else an (N,) array."""
    arr = np.array(values, dtype=float)
    if np.all(arr == arr[0]) and np.all(np.signbit(arr) == np.signbit(arr[0])):
        return float(values[0])
    return arr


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


def _pick(table: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray | float:
    """table[g, k] for each run's group g (a scalar when there is only one group)."""
    return table[0, k] if table.shape[0] == 1 else table[idx, k]


def _sat(u: np.ndarray, limit: float | np.ndarray) -> np.ndarray:
    # hdd_common.saturation.sat elementwise: clip gives the same value for every input (limit >= 0), NaN stays
    # NaN and -0.0 stays -0.0.
    return np.clip(u, -limit, limit)


def _dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a[i] @ b[i] through matmul's per-item vector-vector dot (same kernel as 1-D ``a @ b``)."""
    return np.matmul(a[:, None, :], b[:, :, None])[:, 0, 0]


def _chunk(args: tuple) -> BatchTrajectory:
    return simulate_batch(*args)


def _parallel(runs: list[RunValues], num_samples: int | None, keep_weights: bool,
              workers: int) -> BatchTrajectory:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    bounds = np.linspace(0, len(runs), workers + 1).astype(int)
    jobs = [(runs[a:b], num_samples, keep_weights) for a, b in zip(bounds[:-1], bounds[1:])]
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
        parts = list(pool.map(_chunk, jobs))
    first = parts[0]
    merged = {}
    for name in BatchTrajectory.__slots__:  # type: ignore[attr-defined]
        vals = [getattr(p, name) for p in parts]
        if name == "controller_type":
            merged[name] = [c for v in vals for c in v]
        elif name in ("sample_time", "t"):
            merged[name] = getattr(first, name)
        elif name == "weights":
            merged[name] = None if vals[0] is None else np.concatenate(vals)
        elif name == "final_weights":
            width = max(v.shape[1] for v in vals)
            merged[name] = np.concatenate([v if v.shape[1] == width else np.zeros((v.shape[0], width))
                                           for v in vals])
        else:
            merged[name] = np.concatenate(vals)
    return BatchTrajectory(**merged)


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
        reason = spec.check(seed)
        if reason:
            raise ValueError(reason)
        key = _key(vals, "noise.seed")
        if key not in cache:
            cache[key] = make_plant(vals)
        plants.append(cache[key])
        seeds.append(int(seed))  # type: ignore[call-overload]
    return plants, seeds


def _build_controllers(values: list[Mapping[str, object]]) -> list:
    cache: dict[tuple, object] = {}
    out = []
    for vals in values:
        key = _key(vals)
        if key not in cache:
            cache[key] = make_controller(vals)
        out.append(cache[key])
    return out


def simulate_batch(runs: Sequence[RunValues], num_samples: int | None = None,
                   keep_weights: bool = False, workers: int = 1) -> BatchTrajectory:
    """Run every (plant_values, controller_values) of ``runs`` for ``num_samples`` (default: the runs' common
    plant num_samples) and return all trajectories; row i equals ``simulate(*runs[i], num_samples)``.

    ``workers`` > 1 splits the runs over that many forked processes (each row's arithmetic is the same)."""
    if not runs:
        raise ValueError("simulate_batch needs at least one run")
    if workers > 1 and len(runs) >= 2 * workers:
        return _parallel(list(runs), num_samples, keep_weights, workers)
    plants, seeds = _build_plants([p for p, _ in runs])
    ctrls = _build_controllers([c for _, c in runs])
    N = len(runs)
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

    # --- plant constants (Python floats when uniform over runs) --------------------------------------
    s0 = _uniform([p._s0 for p in plants])  # noqa: SLF001 - the plant's own precomputed constants
    s1 = _uniform([p._s1 for p in plants])  # noqa: SLF001
    s2 = _uniform([p._s2 for p in plants])  # noqa: SLF001
    fc = _uniform([p._fc for p in plants])  # noqa: SLF001
    fs_fc = _uniform([p._fs_fc for p in plants])  # noqa: SLF001
    inv_vs = _uniform([p._inv_vs for p in plants])  # noqa: SLF001
    inv_mass = _uniform([p._inv_mass for p in plants])  # noqa: SLF001
    u_max_p = _uniform([p.u_max for p in plants])
    # LuGre.force (measurement side) uses v / vs and fs - fc as written there.
    vs = _uniform([p.friction.vs for p in plants])
    fs_m_fc = _uniform([p.friction.fs - p.friction.fc for p in plants])

    h = te / substeps
    half = 0.5 * h
    sixth = h / 6.0
    # Stage times exactly as VcmPlant.advance / rk4_integrate3 form them.
    t0s = [k * te for k in range(n)]

    # --- time-only tables, one row per distinct disturbance / reference ------------------------------
    w_in_first, w_in_idx = _groups([p.w_in for p in plants])
    w_in_stage = np.zeros((len(w_in_first), n, substeps, 3))  # at t, t + half, t + h of each sub-step
    w_in_meas = np.zeros((len(w_in_first), n))
    for g, i in enumerate(w_in_first):
        w = plants[i].w_in
        for k, t0 in enumerate(t0s):
            w_in_meas[g, k] = w(t0)
            for j in range(substeps):
                t = t0 + j * h
                w_in_stage[g, k, j] = (w(t), w(t + half), w(t + h))
    if not np.any(w_in_stage):
        w_in_stage = None  # type: ignore[assignment]  # w_in = 0 everywhere: add 0.0 as the plant does
    w_out_first, w_out_idx = _groups([p.w_out for p in plants])
    w_out_tab = np.array([[plants[i].w_out(t0) for t0 in t0s] for i in w_out_first])

    is_pd = np.array([isinstance(c, PdController) for c in ctrls])
    any_pd, any_rise = bool(is_pd.any()), bool((~is_pd).any())
    rise_ctrls = [c for c in ctrls if isinstance(c, RiseNnController)]
    size = rise_ctrls[0].nn.network.size if rise_ctrls else 0
    if any(c.nn.network.size != size for c in rise_ctrls):
        raise ValueError("every RISE-NN run of a batch needs the same nn.neurons")

    def ref_key(c: PdController | RiseNnController) -> Hashable:
        if isinstance(c, RiseNnController):
            net = c.nn.network
            return (c.reference, net.centres.tobytes(), net.width, c.nn.scales)
        return (c.reference,)

    ref_first, ref_idx = _groups([ref_key(c) for c in ctrls])
    ref_tab = np.zeros((len(ref_first), n, 3))
    sigma_tab = np.zeros((len(ref_first), n, size))
    for g, i in enumerate(ref_first):
        c = ctrls[i]
        for k in range(n):
            r = c.reference(k * c.sample_time)
            ref_tab[g, k] = r
            if isinstance(c, RiseNnController):
                sigma_tab[g, k] = c.nn.network.features(c.nn.inputs(*r))

    # --- controller constants -------------------------------------------------------------------------
    u_max_c = _uniform([c.u_max for c in ctrls])
    pole = _uniform([c.derivative.pole for c in ctrls])
    one_m_pole = _uniform([1.0 - c.derivative.pole for c in ctrls])
    te_d = ctrls[0].derivative.sample_time
    kp = _uniform([c.pd.kp if isinstance(c, PdController) else 0.0 for c in ctrls])
    kd = _uniform([c.pd.kd if isinstance(c, PdController) else 0.0 for c in ctrls])
    alpha1 = _uniform([c.alpha1 if isinstance(c, RiseNnController) else 0.0 for c in ctrls])
    gain = _uniform([c.rise.ks + 1.0 if isinstance(c, RiseNnController) else 0.0 for c in ctrls])
    gain_a2 = _uniform([(c.rise.ks + 1.0) * c.rise.alpha2 if isinstance(c, RiseNnController) else 0.0
                        for c in ctrls])
    beta1 = _uniform([c.rise.beta1 if isinstance(c, RiseNnController) else 0.0 for c in ctrls])
    te_rise = te
    nn_on = np.array([isinstance(c, RiseNnController) and c.nn_enabled for c in ctrls])
    any_nn = bool(nn_on.any())
    all_nn = bool(nn_on.all())
    te_k = _uniform([c.nn.sample_time * c.nn.gain if isinstance(c, RiseNnController) else 0.0 for c in ctrls])
    kappa = _uniform([c.nn.kappa if isinstance(c, RiseNnController) else 0.0 for c in ctrls])
    if isinstance(te_k, np.ndarray):
        te_k = te_k[:, None]
    if isinstance(kappa, np.ndarray):
        kappa = kappa[:, None]

    # --- noise: PCG64(seed) blocks of MeasurementNoise.block, scaled by std -------------------------
    stds = [p.noise.std for p in plants]
    block = plants[0].noise.block
    rngs = [np.random.Generator(np.random.PCG64(seed)) if std != 0.0 else None for seed, std in zip(seeds, stds)]
    noise_buf = np.zeros((N, 0))
    noise_base = 0

    # --- outputs ---------------------------------------------------------------------------------------
    shape = (n, N)  # filled one contiguous row per sample, transposed to (N, n) at the end
    Q, V, Z = np.empty(shape), np.empty(shape), np.empty(shape)
    Y, NOISE, WOUT = np.empty(shape), np.empty(shape), np.empty(shape)
    U, URAW, QD, E1, E2, MU = (np.empty(shape) for _ in range(6))
    NNO, WN = np.zeros(shape), np.zeros(shape)
    SAT = np.empty(shape, dtype=bool)
    WH = np.empty((n, N, size)) if keep_weights else None

    q = np.zeros(N)
    v = np.zeros(N)
    z = np.zeros(N)
    prev_y = np.zeros(N)
    deriv = np.zeros(N)
    e2_0 = np.zeros(N)
    integral = np.zeros(N)
    f_hat = np.zeros(N)
    W = np.zeros((N, size))
    WT1, WT2 = np.empty((N, size)), np.empty((N, size))
    zeros = np.zeros(N)

    t1, t2 = np.empty(N), np.empty(N)
    X = np.zeros((3, N))  # (q, v, z): all initial conditions at the origin
    B1, B2, B3, B4 = (np.empty((4, N)) for _ in range(4))  # rows: v_s, v'_s, z'_s, z_s
    K1, K2, K3, K4 = B1[0:3], B2[0:3], B3[0:3], B4[0:3]
    acc, tmp3 = np.empty((3, N)), np.empty((3, N))
    # Constants as (N,) arrays: array-array ufuncs are cheaper than array-Python-float ones.
    s0a, s1a, s2a, fca, fs_fca, inv_vsa, inv_massa = (np.broadcast_to(np.asarray(x, dtype=float), (N,)).copy()
                                                      for x in (s0, s1, s2, fc, fs_fc, inv_vs, inv_mass))

    def deriv_into(vv: np.ndarray, zz: np.ndarray, w: np.ndarray, out_z: np.ndarray, out_v: np.ndarray) -> None:
        # r = v/vs; z' = v - s0 |v| z / (fc + (fs-fc) exp(-r r)); v' = (u + w_in - (s0 z + s1 z' + s2 v)) / M
        # (IEEE + and * are commutative, so operand order inside one operation does not matter.)
        np.multiply(vv, inv_vsa, out=t1)
        np.multiply(t1, t1, out=t1)
        np.negative(t1, out=t1)
        np.exp(t1, out=t1)
        np.multiply(t1, fs_fca, out=t1)
        np.add(t1, fca, out=t1)
        np.abs(vv, out=t2)
        np.multiply(t2, s0a, out=t2)
        np.multiply(t2, zz, out=t2)
        np.divide(t2, t1, out=t2)
        np.subtract(vv, t2, out=out_z)
        np.multiply(zz, s0a, out=t1)
        np.multiply(out_z, s1a, out=t2)
        np.add(t1, t2, out=t1)
        np.multiply(vv, s2a, out=t2)
        np.add(t1, t2, out=t1)
        np.subtract(w, t1, out=t1)
        np.multiply(t1, inv_massa, out=out_v)


    for k in range(n):
        # ----- measure(k)
        if k >= noise_base + noise_buf.shape[1]:
            noise_base += noise_buf.shape[1]
            # Only the last block may be drawn short (nothing is drawn after it, so the stream is unaffected).
            size_now = min(block, n - noise_base)
            noise_buf = np.zeros((N, size_now))
            for i, rng in enumerate(rngs):
                if rng is not None:
                    noise_buf[i] = rng.standard_normal(size_now) * stds[i]
        noise = noise_buf[:, k - noise_base]
        w_out = _pick(w_out_tab, w_out_idx, k)
        y = q + w_out + noise
        Q[k], V[k], Z[k], Y[k], NOISE[k] = q, v, z, y, noise
        WOUT[k] = w_out
        # ----- controller update(k, y)
        r = ref_tab[0, k] if ref_tab.shape[0] == 1 else ref_tab[ref_idx, k]
        qd, qd_dot = (r[0], r[1]) if r.ndim == 1 else (r[:, 0], r[:, 1])
        e1 = qd - y
        if k > 0:
            slope = (y - prev_y) / te_d
            deriv = pole * deriv + one_m_pole * slope
        prev_y = y
        e1_dot = qd_dot - deriv
        if any_rise:
            e2 = e1_dot + alpha1 * e1
            if k == 0:
                e2_0 = e2
            mu_r = gain * (e2 - e2_0) + integral
            integral = integral + te_rise * (gain_a2 * e2 + beta1 * np.sign(e2))
            if any_nn:
                sig = sigma_tab[0, k] if sigma_tab.shape[0] == 1 else sigma_tab[ref_idx, k]
                if sig.ndim == 1:
                    sig = np.broadcast_to(sig, (N, size))
                fh = f_hat
                f_hat = fh + te_rise * _dot_rows(W, sig)
                wn = np.sqrt(_dot_rows(W, W))
                if keep_weights:
                    WH[k] = W  # type: ignore[index]
                # W + (Te K) (sigma e2 - kappa W), in place (the reported W_k was copied above)
                np.multiply(sig, e2[:, None], out=WT1)
                np.multiply(W, kappa, out=WT2)
                np.subtract(WT1, WT2, out=WT1)
                np.multiply(WT1, te_k, out=WT1)
                np.add(W, WT1, out=W)
                if not all_nn:
                    fh = np.where(nn_on, fh, 0.0)
                    wn = np.where(nn_on, wn, 0.0)
                    f_hat = np.where(nn_on, f_hat, 0.0)
                    W = np.where(nn_on[:, None], W, 0.0)
            else:
                fh, wn = zeros, zeros
                if keep_weights:
                    WH[k] = 0.0  # type: ignore[index]
            u_raw_r = fh + mu_r
        if any_pd:
            mu_p = kp * e1 + kd * e1_dot
            mu_p = mu_p + 0.0  # the PD offset (0 without a switch), added as PdController does
        if any_pd and any_rise:
            mu = np.where(is_pd, mu_p, mu_r)
            u_raw = np.where(is_pd, mu_p, u_raw_r)
            e2 = np.where(is_pd, 0.0, e2)
            fh = np.where(is_pd, 0.0, fh)
            wn = np.where(is_pd, 0.0, wn)
        elif any_pd:
            mu = u_raw = mu_p
            e2, fh, wn = zeros, zeros, zeros
        else:
            mu, u_raw = mu_r, u_raw_r
        u = _sat(u_raw, u_max_c)
        U[k], URAW[k], QD[k], E1[k], E2[k], MU[k] = u, u_raw, qd, e1, e2, mu
        NNO[k], WN[k] = fh, wn
        SAT[k] = np.abs(u_raw) > u_max_c
        # ----- plant.advance(u): zero-order hold, RK4 with `substeps` steps (rk4_integrate3's arithmetic)
        u_held = _sat(u, u_max_p)
        wk = None if w_in_stage is None else (
            w_in_stage[0, k] if w_in_stage.shape[0] == 1 else w_in_stage[w_in_idx, k])
        w0 = u_held + 0.0 if wk is None else None  # w_in = 0: u + w_in as the plant adds it
        for j in range(substeps):
            if wk is None:
                wa = wb = wc = w0
            elif wk.ndim == 2:
                wa, wb, wc = u_held + wk[j, 0], u_held + wk[j, 1], u_held + wk[j, 2]
            else:
                wa, wb, wc = u_held + wk[:, j, 0], u_held + wk[:, j, 1], u_held + wk[:, j, 2]
            # rk4_integrate3 on X = [q, v, z]: K_s = f(stage) = [v_s, v'_s, z'_s]; stage states of (v, z) are
            # X[1:] + c K_{s-1}[1:], written into rows 0 and 3 of B_s so that K_s = B_s[0:3] holds v_s directly.
            np.copyto(B1[0], X[1])
            deriv_into(X[1], X[2], wa, B1[2], B1[1])
            for Bs, Kp, coef, w in ((B2, B1, half, wb), (B3, B2, half, wb), (B4, B3, h, wc)):
                st = Bs[0::3]
                np.multiply(Kp[1:3], coef, out=st)
                np.add(st, X[1:3], out=st)
                deriv_into(Bs[0], Bs[3], w, Bs[2], Bs[1])
            # X + sixth * (K1 + 2 K2 + 2 K3 + K4), left to right, all three states at once
            np.multiply(K2, 2.0, out=acc)
            np.add(acc, K1, out=acc)
            np.multiply(K3, 2.0, out=tmp3)
            np.add(acc, tmp3, out=acc)
            np.add(acc, K4, out=acc)
            np.multiply(acc, sixth, out=acc)
            np.add(acc, X, out=X)
        q, v, z = X[0].copy(), X[1].copy(), X[2].copy()

    # Recorded-only series, vectorised over all samples: LuGre.force(v, z) and w_in(t_k).
    Q, V, Z, Y, NOISE, WOUT, U, URAW, QD, E1, E2, MU, NNO, WN, SAT = (
        np.ascontiguousarray(x.T) for x in (Q, V, Z, Y, NOISE, WOUT, U, URAW, QD, E1, E2, MU, NNO, WN, SAT))
    if WH is not None:
        WH = np.ascontiguousarray(WH.transpose(1, 0, 2))
    col = (lambda x: x if isinstance(x, float) else x[:, None])  # noqa: E731
    rr = V / col(vs)
    g = col(fc) + col(fs_m_fc) * np.exp(-rr * rr)
    zdot = V - col(s0) * np.abs(V) * Z / g
    friction = col(s0) * Z + col(s1) * zdot + col(s2) * V
    w_in_rec = (np.broadcast_to(w_in_meas[0], (N, n)).copy() if w_in_meas.shape[0] == 1
                else w_in_meas[w_in_idx])
    bad = ~np.isfinite(Y)
    diverged = np.where(bad.any(axis=1), bad.argmax(axis=1), -1)
    final_w = W if any_rise else np.zeros((N, 0))
    if any_pd and any_rise:
        final_w = np.where(is_pd[:, None], 0.0, W)
    return BatchTrajectory(
        [c.controller_type for c in ctrls], te, np.array(t0s), Y, Q, V, Z, friction, w_in_rec, WOUT, NOISE,
        U, URAW, QD, E1, E2, MU, NNO, WN, SAT, final_w, WH, diverged)
