"""Where what the exit-force fit leaves comes from: drive-locked, hinge crossings, tip state, or the rest.

``bench_exit_channels.txt`` feeds what :func:`reduced.detent.fit_exit_force` leaves below 25 Hz back into the
reduced model as random-phase tones of the same band rms; that reproduces the chain's upper edge at the
default contact (guide time constant 2e-4 s, h = 5e-5 s) but not at the stiffest one (5e-5 s, h = 2.5e-5 s).
This benchmark takes the same chain run at each of these two contacts (bench_exit_channels' ``chain()``, 30 s
at 2.5 Hz from the reduced orbit with the tip moved by 3 mm along the sleeve axis, 5 mm cells, against the
reduced model with the flare, 2 s skipped), low-passes what the fit leaves (``left``) below 25 Hz (zero-phase
Butterworth, sosfiltfilt) and asks, band by band (0.2-1.5, 1.5-4, 4-10, 10-25 Hz), what fraction of its
variance each candidate explains, cross-validated (fit on one half of the samples, score on the other, both
ways, the mean; a fraction <= 0 means the candidate predicts nothing beyond the mean):

(a) drive-locked: the mean of the signal in 200 bins of the drive phase t f mod 1;
(b) hinge crossings: FIR kernels (lags 0-200 ms in 10 ms hat functions: the signal is band-limited to 25 Hz,
    so finer lags are not identifiable) driven by impulses at the times the chain's own ell/ds passes an
    integer where a hinge sits (every integer in the fine band), one kernel per direction (out: ell
    increasing, in: decreasing); variants with the impulse scaled by abs(ell') or by M^2/(2B) at the crossing;
    the best one over all of the signal is tabulated. The superposed-epoch mean of the signal after the
    crossings of each direction (peak, decay to 1/e), with its chance level from randomly shifted crossing
    times, rides along;
(c) tip state: least squares on the monomials of degree <= 3 of (ell - mean, ell', theta_L), those times
    sign(ell'), and the tip's lateral velocity (degree 1-3);
(all) the three candidates' regressors together;
(d) the signal's top 6 spectral peaks below 25 Hz (Hann periodogram), in Hz, cycles per drive period and rms,
    before and after removing all the candidates (fitted on all samples), beside the chain's ell's peaks.
Two candidates beyond the brief ride along: (c') the tip state's deviation from its drive-locked orbit, linear,
with coefficients periodic in the drive phase (harmonics 0-4; a Floquet-like linear response), and (e) a force
periodic in the chain's ell with the cell's period, beyond the fit's ripple (cell harmonics 1-4 times 1,
M^2/(2B), sign(ell') and sign(ell') M^2/(2B); the fit's ripple is M^2/(2B) times one sinusoid per |theta_L|
quartile), tabulated with the three. Regressors with the tip's axial acceleration are left out on purpose: the
residual R = m (y'' + g) + c y' - F_y contains it, so a regression on (y, y', y'') with drive-periodic
coefficients re-expresses R's own definition, whatever drives it.

The regressions are ridge least squares on standardized, equally low-passed regressors, the penalty picked by a
2-fold cross-validation inside the train half (so that many regressors do not lose to their own noise);
candidates together are backfitted, block by block, each with its own penalty; (a) is the plain bin mean (its
200 bins' noise costs a few % on the test half; the drive harmonics under ridge ride along as its regularized
counterpart). Each candidate is fitted once to the whole
signal below 25 Hz (a physical source acts in all bands alike); the band fractions score its prediction
band-passed (zero-phase) to each band against the signal in that band. SI units; forces reported in mN.

Run: ``python benchmarks/bench_exit_residual.py``; output benchmarks/bench_exit_residual.txt (``--only tc2e-4``:
one contact, printed, the .txt left as it is).
The chain's series are stored in benchmarks/results/bench_exit_residual/<contact>.npz and reused when
present (one 30 s chain run per contact, a few minutes each, run one at a time), so the analysis reruns
without simulating.
"""
import argparse
import math
import sys
from pathlib import Path

import numpy as np
from scipy import signal as sps

from reduced.detent import exit_force_series, fit_exit_force
from reduced.flare import Flare
from reduced.floquet import perturbed_orbit_state

from bench_exit_channels import DS, FIT_FREQ, FIT_SECONDS, LIGHT, chain

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_exit_residual"
SKIP = 2.0                       # [s] left out at the start (the fit's skip)
DY = 3e-3                        # [m] the start's axial offset (reduced.tasks.exit_force)
#: contact -> (label, guide solref, timestep [s], what the fit leaves by band [mN] in bench_exit_channels.txt)
CONTACTS = {
    "tc2e-4": ("contact time constant 2e-4 s, h 5e-5 s (the default)", (2e-4, 1.0), 5e-5, (3.4, 3.8, 7.2, 13.9)),
    "tc5e-5": ("contact time constant 5e-5 s, h 2.5e-5 s (the stiffest)", (5e-5, 1.0), 2.5e-5, (8.1, 12.1, 16.4, 23.9)),
}
F_CUT = 25.0                     # [Hz] the analysed signal: what the fit leaves below this
BANDS = ((0.2, 1.5), (1.5, 4.0), (4.0, 10.0), (10.0, 25.0))   # [Hz]
PHASE_BINS = 200
LAG_MAX = 0.2                    # [s] the crossing kernels' length
LAG_STEP = 1e-2                  # [s] their resolution (the signal is band-limited to 25 Hz: ~20 ms)
POLY_DEGREE = 3
N_PEAKS = 6


# ---------------------------------------------------------------------------------------------- the chain's run

def simulate(contact: str) -> dict:
    """One chain run at ``contact`` as bench_exit_channels' task does, and its exit-force series."""
    _, solref, h, _ = CONTACTS[contact]
    params = LIGHT.replace(freq=FIT_FREQ)
    res = chain(solref, h).run(params, FIT_SECONDS, perturbed_orbit_state(params, DY, origin="exit_force"))
    if res.outcome != "sustained":
        return {"outcome": np.array(res.outcome)}
    s = exit_force_series(res, params, DS, flare=Flare(), skip=SKIP)
    fit = fit_exit_force(res, params, DS, flare=Flare(), skip=SKIP)
    keep = np.asarray(res.t) >= res.t[0] + SKIP
    return dict(outcome=np.array(res.outcome), t=s.t, ell=s.ell, ell_dot=s.ell_dot, theta_tip=s.theta_tip,
                configurational_force=s.configurational_force, residual=s.residual, left=s.left,
                freq=np.array(s.freq), ds=np.array(s.ds),
                ell_chain=np.asarray(res.ell)[keep], theta_chain=np.asarray(res.theta_tip)[keep],
                x_tip=np.asarray(res.x_tip)[keep], y_tip=np.asarray(res.y_tip)[keep],
                vx_tip=np.asarray(res.extra["vx_tip"])[keep], vy_tip=np.asarray(res.extra["vy_tip"])[keep],
                fit_residual_bands=np.array(fit.residual_bands, float))


def stored(path: Path, make) -> dict:
    """The arrays stored at ``path`` (npz), made by ``make()`` (a chain run) and stored first where absent."""
    if not path.exists():
        print(f"{path.stem}: simulating {FIT_SECONDS:g} s of the chain ...", flush=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **make())
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def series(contact: str) -> dict:
    """The stored series of ``contact``, simulated and stored first where absent."""
    return stored(STORE / f"{contact}.npz", lambda: simulate(contact))


# ------------------------------------------------------------------------------------------------- filters

def lowpass(x: np.ndarray, fs: float) -> np.ndarray:
    """Zero-phase low-pass below F_CUT [Hz] along axis 0 (Butterworth order 6, forward and back)."""
    return sps.sosfiltfilt(sps.butter(6, F_CUT, fs=fs, output="sos"), x, axis=0)


def bandpass(x: np.ndarray, fs: float, lo: float, hi: float) -> np.ndarray:
    """Zero-phase band-pass [lo, hi] Hz (Butterworth order 4 per edge, forward and back)."""
    return sps.sosfiltfilt(sps.butter(4, (lo, hi), btype="band", fs=fs, output="sos"), x, axis=0)


# ----------------------------------------------------------------------------------------------- the folds

MARGIN = 2.0                     # [s] of the test half next to the split left out of the score (filter spread)


def folds(n: int, fs: float) -> list:
    """(train mask, test mask) for the two halves, each way round; the test half less MARGIN at the split."""
    half, m = n // 2, int(MARGIN * fs)
    first = np.zeros(n, bool)
    first[:half] = True
    out = []
    for train in (first, ~first):
        test = ~train
        test[half - m:half + m] = False
        out.append((train, test))
    return out


def scores(x: np.ndarray, predictions: list, fs: float, fold_masks: list) -> dict:
    """Fraction of the variance of x explained, per band and over all of x ('all'), by the fold predictions
    (``predictions[k]``: the model fitted on fold k's train half, evaluated at every sample), scored on each
    fold's test half and averaged over the folds."""
    out = {"folds": {}}
    for key in ["all"] + list(BANDS):
        fr = []
        for p, (_, test) in zip(predictions, fold_masks):
            e = x - p
            xb, eb = (x, e) if key == "all" else (bandpass(x, fs, *key), bandpass(e, fs, *key))
            xt = xb[test] - (xb[test].mean() if key == "all" else 0.0)
            fr.append(1.0 - np.mean((eb[test] - (eb[test].mean() if key == "all" else 0.0)) ** 2) / np.mean(xt ** 2))
        out[key] = float(np.mean(fr))
        out["folds"][key] = tuple(float(v) for v in fr)
    return out


#: Ridge penalties tried, relative to the rows fitted (the columns standardized): picked per fit by a 2-fold
#: cross-validation inside its train half, so that a candidate with many regressors does not lose to its noise.
ALPHAS = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)


def _ridge(Z: np.ndarray, y: np.ndarray, alphas) -> list:
    """Ridge coefficients of centred y on centred Z for each relative penalty (0: least squares, SVD cut at
    1e-10 of the largest singular value)."""
    zm, ym = Z.mean(axis=0), y.mean()
    U, s, Vt = np.linalg.svd(Z - zm, full_matrices=False)
    uy = U.T @ (y - ym)
    out = []
    for a in alphas:
        lam = a * len(y)
        f = np.where(s > 1e-10 * s[0], s / (s * s + lam), 0.0) if lam == 0 else s / (s * s + lam)
        c = Vt.T @ (f * uy)
        out.append((c, ym - zm @ c))
    return out


def ridge_fit(Z: np.ndarray, x: np.ndarray, rows: np.ndarray) -> tuple:
    """(coefficients, intercept, penalty) of x on Z over the rows (a mask): the penalty of ALPHAS with the least
    squared error over the rows' two halves, each predicted from the other; then refitted on all the rows."""
    idx = np.flatnonzero(rows)
    h = idx.size // 2
    err = np.zeros(len(ALPHAS))
    for tr, te in ((idx[:h], idx[h:]), (idx[h:], idx[:h])):
        for k, (c, c0) in enumerate(_ridge(Z[tr], x[tr], ALPHAS)):
            err[k] += np.sum((x[te] - Z[te] @ c - c0) ** 2)
    a = ALPHAS[int(np.argmin(err))]
    (c, c0), = _ridge(Z[idx], x[idx], (a,))
    return c, c0, a


def regress(x: np.ndarray, X: np.ndarray, fold_masks: list) -> list:
    """Ridge regression of x on the columns X (standardized; :func:`ridge_fit`) on each fold's train half;
    the predictions at every sample."""
    sd = X.std(axis=0)
    Z = X / np.where(sd > 0, sd, 1.0)
    out = []
    for train, _ in fold_masks:
        c, c0, _ = ridge_fit(Z, x, train)
        out.append(Z @ c + c0)
    return out


SWEEPS = 4


def fit_blocks(x: np.ndarray, blocks: list, rows: np.ndarray) -> np.ndarray:
    """Candidates together: backfitting over the blocks of columns (each standardized), each block's ridge
    (:func:`ridge_fit`, its own penalty) fitted to x less the other blocks' current predictions, SWEEPS
    sweeps, on the rows (a mask); the summed prediction at every sample."""
    Zs = [B / np.where(B.std(axis=0) > 0, B.std(axis=0), 1.0) for B in blocks]
    pred = [np.zeros(len(x)) for _ in Zs]
    for _ in range(SWEEPS):
        for i, Z in enumerate(Zs):
            c, c0, _ = ridge_fit(Z, x - sum(pred) + pred[i], rows)
            pred[i] = Z @ c + c0
    return sum(pred)


def regress_blocks(x: np.ndarray, blocks: list, fold_masks: list) -> list:
    """:func:`fit_blocks` on each fold's train half; the predictions at every sample."""
    return [fit_blocks(x, blocks, train) for train, _ in fold_masks]


# ---------------------------------------------------------------------------------------------- candidates

def drive_phase(t: np.ndarray, freq: float) -> np.ndarray:
    return np.mod(t * freq, 1.0)


def drive_locked(x: np.ndarray, t: np.ndarray, freq: float, fold_masks: list) -> list:
    """(a) the mean of x in PHASE_BINS bins of the drive phase, from each train half."""
    b = np.minimum((drive_phase(t, freq) * PHASE_BINS).astype(int), PHASE_BINS - 1)
    out = []
    for train, _ in fold_masks:
        s = np.bincount(b[train], x[train], PHASE_BINS)
        c = np.bincount(b[train], None, PHASE_BINS)
        mean = np.where(c > 0, s / np.maximum(c, 1), 0.0)
        out.append(mean[b])
    return out


def drive_harmonics(t: np.ndarray, freq: float) -> np.ndarray:
    """Columns sin, cos (2 pi k f t), k f <= F_CUT: the drive-locked part of a signal below F_CUT (for the
    joint regression; the same space as the phase-bin mean of a signal band-limited to F_CUT)."""
    k = np.arange(1, int(F_CUT / freq) + 1)
    arg = 2 * math.pi * freq * np.outer(t, k)
    return np.column_stack([np.sin(arg), np.cos(arg)])


def crossings(t: np.ndarray, ell: np.ndarray, ds: float) -> dict:
    """Times [s] where ell/ds passes an integer, by direction ('out': ell increasing, 'in': decreasing), and
    the sample index just before each."""
    n = np.floor(ell / ds)
    i = np.flatnonzero(np.diff(n) != 0)
    out = {}
    for name, sign in (("out", 1), ("in", -1)):
        j = i[np.sign(np.diff(n)[i]) == sign]
        level = (n[j] + (1 if sign > 0 else 0)) * ds
        tc = t[j] + (level - ell[j]) / (ell[j + 1] - ell[j]) * (t[j + 1] - t[j])
        out[name] = (tc, j)
    return out


N_LAGS = int(round(LAG_MAX / LAG_STEP)) + 1


def fir_columns(t: np.ndarray, tc: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Columns of a kernel h(tau) = sum_j h_j hat((tau - j LAG_STEP) / LAG_STEP), j = 0..N_LAGS-1, driven by
    impulses of weight w at the times tc: column j is sum_c w_c hat((t - tc_c) / LAG_STEP - j)."""
    dt = float(np.median(np.diff(t)))
    cols = np.zeros((t.size, N_LAGS))
    span = np.arange(int((LAG_MAX + LAG_STEP) / dt) + 2)
    i0 = np.searchsorted(t, tc)
    for c in range(tc.size):
        idx = i0[c] + span
        idx = idx[idx < t.size]
        u = (t[idx] - tc[c]) / LAG_STEP
        j = np.floor(u).astype(int)
        fr = u - j
        for jj, ww in ((j, 1.0 - fr), (j + 1, fr)):
            ok = (jj >= 0) & (jj < N_LAGS)
            np.add.at(cols, (idx[ok], jj[ok]), w[c] * ww[ok])
    return cols


def crossing_weights(d: dict, cr: dict) -> dict:
    """Impulse weights per variant and direction: 1, abs(ell') and M^2/(2B) at the crossing."""
    out = {}
    for v in ("unit", "abs(ell')", "M^2/2B"):
        out[v] = {}
        for name, (tc, j) in cr.items():
            if v == "unit":
                out[v][name] = np.ones(tc.size)
            elif v == "abs(ell')":
                out[v][name] = np.abs(np.interp(tc, d["t"], d["ell_dot"]))
            else:
                out[v][name] = np.interp(tc, d["t"], d["configurational_force"])
    return out


def state_columns(d: dict) -> np.ndarray:
    """(c) monomials of degree 1..POLY_DEGREE of (ell - mean, ell', theta_L) (each scaled by its std), the
    same times sign(ell') with sign(ell') itself, and the lateral tip velocity to degree 1..POLY_DEGREE."""
    z = [d["ell"] - d["ell"].mean(), d["ell_dot"], d["theta_tip"]]
    z = [v / v.std() for v in z]
    mono = []
    for a in range(POLY_DEGREE + 1):
        for b in range(POLY_DEGREE + 1 - a):
            for c in range(POLY_DEGREE + 1 - a - b):
                if a + b + c >= 1:
                    mono.append(z[0] ** a * z[1] ** b * z[2] ** c)
    sg = np.sign(d["ell_dot"])
    vx = d["vx_tip"] / d["vx_tip"].std()
    return np.column_stack(mono + [sg] + [sg * m for m in mono] + [vx ** k for k in range(1, POLY_DEGREE + 1)])


FLOQUET_HARMONICS = 4


def phase_mean(v: np.ndarray, t: np.ndarray, freq: float) -> np.ndarray:
    """The drive-locked part of v: its mean in PHASE_BINS bins of the drive phase, at every sample."""
    b = np.minimum((drive_phase(t, freq) * PHASE_BINS).astype(int), PHASE_BINS - 1)
    return (np.bincount(b, v, PHASE_BINS) / np.maximum(np.bincount(b, None, PHASE_BINS), 1))[b]


def deviation_columns(d: dict) -> np.ndarray:
    """(c') a force linear in the tip state's deviation from its drive-locked orbit, with coefficients periodic
    in the drive phase (a linear time-periodic response, as a Floquet linearization has): the deviations dz of
    (ell, ell', theta_L, lateral tip velocity) from their drive-phase means, times 1, sin and cos(2 pi k f t),
    k = 1..FLOQUET_HARMONICS."""
    t, freq = d["t"], float(d["freq"])
    dz = [v - phase_mean(v, t, freq) for v in (d["ell"], d["ell_dot"], d["theta_tip"], d["vx_tip"])]
    dz = [v / v.std() for v in dz]
    arg = 2 * math.pi * freq * t
    cols = []
    for v in dz:
        cols.append(v)
        for k in range(1, FLOQUET_HARMONICS + 1):
            cols += [v * np.sin(k * arg), v * np.cos(k * arg)]
    return np.column_stack(cols)


CELL_HARMONICS = 4
CELL_WEIGHTS = ("1", "M^2/2B", "sign(ell')", "sign(ell') M^2/2B")


def cell_columns(d: dict, harmonics=range(1, CELL_HARMONICS + 1), weights=CELL_WEIGHTS) -> np.ndarray:
    """(e) a force periodic in the chain's ell with the cell's period, beyond the fit's ripple (which is
    M^2/(2B) times one sinusoid per |theta_L| quartile): sin and cos(k 2 pi ell / ds) for the harmonics k,
    times each of the weights 1, M^2/(2B) (scaled by its std), sign(ell') and sign(ell') M^2/(2B) (a
    direction-dependent, hysteretic ripple)."""
    phi = 2 * math.pi * d["ell_chain"] / float(d["ds"])
    fe = d["configurational_force"] / d["configurational_force"].std()
    sg = np.sign(d["ell_dot"])
    w = {"1": np.ones(phi.size), "M^2/2B": fe, "sign(ell')": sg, "sign(ell') M^2/2B": sg * fe}
    return np.column_stack([w[n] * f(k * phi) for k in harmonics for n in weights for f in (np.sin, np.cos)])


NULL_SHIFTS = 5


def shifted(cr: dict, t: np.ndarray, seed: int) -> dict:
    """The crossing times circularly shifted by one random offset (the null of (b): same count and spacing)."""
    span = t[-1] - t[0]
    off = np.random.default_rng(seed).uniform(1.0, span - 1.0)
    out = {}
    for k, (tc, j) in cr.items():
        sh = np.sort(t[0] + np.mod(tc - t[0] + off, span))
        out[k] = (sh, np.searchsorted(t, sh))
    return out


# -------------------------------------------------------------------------------------- epochs and peaks

EPOCH = (-0.05, 0.25)            # [s] around each crossing


def epoch_mean(x: np.ndarray, t: np.ndarray, tc: np.ndarray) -> tuple:
    """Superposed-epoch mean of x over EPOCH around the crossings tc: (lags [s], mean)."""
    dt = float(np.median(np.diff(t)))
    lags = np.arange(int(EPOCH[0] / dt), int(EPOCH[1] / dt) + 1)
    i0 = np.round((tc - t[0]) / dt).astype(int)
    i0 = i0[(i0 + lags[0] >= 0) & (i0 + lags[-1] < t.size)]
    return lags * dt, x[i0[:, None] + lags[None, :]].mean(axis=0)


EPOCH_SHIFTS = 40


def epoch_noise(x: np.ndarray, t: np.ndarray, tc: np.ndarray) -> float:
    """The chance level of an epoch mean: the median over EPOCH_SHIFTS random circular shifts of the crossing
    times (the same count and spacing) of the largest |epoch mean| at lags >= 0."""
    rng = np.random.default_rng(0)
    span = t[-1] - t[0]
    out = []
    for _ in range(EPOCH_SHIFTS):
        sh = t[0] + np.mod(tc - t[0] + rng.uniform(1.0, span - 1.0), span)
        lag, em = epoch_mean(x, t, np.sort(sh))
        out.append(np.max(np.abs(em[lag >= 0])))
    return float(np.median(out))


def peak_decay(lag: np.ndarray, h: np.ndarray) -> tuple:
    """(peak value, its lag, decay time) of a response over lag >= 0: the decay time is the last lag after
    the peak where |h| exceeds |peak| / e, less the peak's lag (the window's end: not decayed within it)."""
    sel = lag >= 0
    lag, h = lag[sel], h[sel]
    k = int(np.argmax(np.abs(h)))
    above = np.flatnonzero(np.abs(h[k:]) > np.abs(h[k]) / math.e)
    return float(h[k]), float(lag[k]), float(lag[k + above[-1]] - lag[k])


def spectral_peaks(x: np.ndarray, fs: float, n_peaks: int = N_PEAKS, f_min: float = 0.1) -> list:
    """Top n_peaks local maxima of the Hann periodogram of x in [f_min, F_CUT] Hz: (f [Hz], rms [N]) with the
    rms from the peak's +-2 bins (the periodogram scaled so that it sums to x's variance)."""
    x = x - x.mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size))) ** 2
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    spec[0] = 0.0
    spec *= x.var() / spec.sum()
    sel = (f >= f_min) & (f <= F_CUT)
    pk, _ = sps.find_peaks(np.where(sel, spec, 0.0), distance=3)
    pk = pk[np.argsort(spec[pk])[::-1][:n_peaks]]
    return [(float(f[k]), float(math.sqrt(spec[max(k - 2, 0):k + 3].sum()))) for k in sorted(pk)]


# ------------------------------------------------------------------------------------------------ analysis

def hinge_levels() -> np.ndarray:
    """The chain's external lengths [m] at which a hinge sits at the exit (L - its arc length from the bottom)."""
    from bench_edge_convergence import BAND
    from mjsim.builder import segment_lengths
    L = LIGHT.rod_length
    return L - np.cumsum(segment_lengths(L, 80, BAND))


def hinge_crossings(d: dict) -> dict:
    """:func:`crossings` of the chain's own ell through multiples of ds, kept where a hinge sits at that level."""
    ds, levels = float(d["ds"]), hinge_levels()
    cr = crossings(d["t"], d["ell_chain"], ds)
    out = {}
    for name, (tc, j) in cr.items():
        lev = np.interp(tc, d["t"], d["ell_chain"])
        ok = np.min(np.abs(lev[:, None] - levels[None, :]), axis=1) < 1e-3 * ds
        out[name] = (tc[ok], j[ok])
    return out


def analyse(d: dict) -> dict:
    t = d["t"]
    fs = 1.0 / float(np.median(np.diff(t)))
    freq = float(d["freq"])
    x = lowpass(d["left"], fs)
    fm = folds(t.size, fs)
    r = {"fs": fs, "n": t.size,
         "rms": {"all": float(x.std()), **{b: float(np.sqrt(np.mean(bandpass(x, fs, *b) ** 2))) for b in BANDS}}}
    r["a"] = scores(x, drive_locked(x, t, freq, fm), fs, fm)
    H = lowpass(drive_harmonics(t, freq), fs)
    r["a harmonics"] = scores(x, regress(x, H, fm), fs, fm)
    cr = hinge_crossings(d)
    r["crossings"] = {k: v[0].size for k, v in cr.items()}
    r["ell offset"] = float(np.mean(d["ell_chain"] - d["ell"]))
    r["ell range"] = (float(d["ell_chain"].min()), float(d["ell_chain"].max()))
    weights = crossing_weights(d, cr)
    cols = {v: lowpass(np.column_stack([fir_columns(t, cr[k][0], w[k]) for k in ("out", "in")]), fs)
            for v, w in weights.items()}
    r["b"] = {v: scores(x, regress(x, C, fm), fs, fm) for v, C in cols.items()}
    best = max(r["b"], key=lambda v: r["b"][v]["all"])
    r["b best"] = best
    S = lowpass(state_columns(d), fs)
    r["c"] = scores(x, regress(x, S, fm), fs, fm)
    r["a+b"] = scores(x, regress_blocks(x, [H, cols[best]], fm), fs, fm)
    r["a+c"] = scores(x, regress_blocks(x, [H, S], fm), fs, fm)
    r["b+c"] = scores(x, regress_blocks(x, [cols[best], S], fm), fs, fm)
    ALL = [H, cols[best], S]
    r["all"] = scores(x, regress_blocks(x, ALL, fm), fs, fm)
    D = lowpass(deviation_columns(d), fs)
    r["c'"] = scores(x, regress_blocks(x, [H, D], fm), fs, fm)
    r["all+c'"] = scores(x, regress_blocks(x, ALL + [D], fm), fs, fm)
    E = lowpass(cell_columns(d), fs)
    r["e"] = scores(x, regress(x, E, fm), fs, fm)
    r["all+e"] = scores(x, regress_blocks(x, ALL + [E], fm), fs, fm)
    r["b+e"] = scores(x, regress_blocks(x, [cols[best], E], fm), fs, fm)
    r["e parts"] = {}
    for name, ks, ws in (("k = 1, weights 1 and M^2/2B", [1], CELL_WEIGHTS[:2]),
                         ("k = 1, all four weights", [1], CELL_WEIGHTS),
                         (f"k = 2-{CELL_HARMONICS}, weights 1 and M^2/2B", range(2, CELL_HARMONICS + 1), CELL_WEIGHTS[:2]),
                         (f"k = 1-{CELL_HARMONICS}, weights 1 and M^2/2B (no direction)", range(1, CELL_HARMONICS + 1),
                          CELL_WEIGHTS[:2])):
        r["e parts"][name] = scores(x, regress(x, lowpass(cell_columns(d, ks, ws), fs), fm), fs, fm)
    null = []
    for k in range(NULL_SHIFTS):
        crs = shifted(cr, t, k)
        w = crossing_weights(d, crs)[best]
        C = lowpass(np.column_stack([fir_columns(t, crs[q][0], w[q]) for q in ("out", "in")]), fs)
        null.append(scores(x, regress(x, C, fm), fs, fm))
    r["b null"] = {b: float(np.median([n[b] for n in null])) for b in null[0] if b != "folds"}
    r["n columns"] = {"a": PHASE_BINS, "a harmonics": H.shape[1], "b": cols[best].shape[1], "c": S.shape[1],
                      "all": sum(B.shape[1] for B in ALL)}
    # the kernels (unit impulses, with the drive harmonics, all samples) and the epoch means
    Z = np.column_stack([cols["unit"], H])
    sd = Z.std(axis=0)
    coef, _, r["kernel penalty"] = ridge_fit(Z / sd, x, np.ones(t.size, bool))
    coef = coef / sd
    lag = np.arange(N_LAGS) * LAG_STEP
    r["kernel"] = {k: peak_decay(lag, coef[i * N_LAGS:(i + 1) * N_LAGS]) for i, k in enumerate(("out", "in"))}
    full = [np.ones(t.size, bool)]
    x_a = x - drive_locked(x, t, freq, [(full[0], full[0])])[0]
    r["epoch"] = {}
    for k in ("out", "in"):
        el, em = epoch_mean(x, t, cr[k][0])
        el2, em2 = epoch_mean(x_a, t, cr[k][0])
        r["epoch"][k] = (peak_decay(el, em), peak_decay(el2, em2), float(np.std(em)), float(np.std(em2)),
                         epoch_noise(x_a, t, cr[k][0]))
    # what is left
    rest = x - fit_blocks(x, ALL + [E], np.ones(t.size, bool))
    r["peaks"] = spectral_peaks(x, fs)
    ell = lowpass(d["ell_chain"], fs)
    r["ell peaks"] = spectral_peaks(ell, fs)

    r["peaks rest"] = spectral_peaks(rest, fs)
    r["rest rms"] = {"all": float(rest.std()), **{b: float(np.sqrt(np.mean(bandpass(rest, fs, *b) ** 2))) for b in BANDS}}
    return r


# ------------------------------------------------------------------------------------------------- report

def pct(v: float) -> str:
    return f"{100 * v:.0f}" if v > -9.995 else "< -999"


def band_name(b) -> str:
    return f"{b[0]:g}-{b[1]:g} Hz" if b != "all" else f"all < {F_CUT:g} Hz"


def report(contact: str, d: dict, r: dict) -> list:
    label, _, _, ref = CONTACTS[contact]
    fb = d["fit_residual_bands"]
    freq = float(d["freq"])
    ls = [f"## {contact}: {label}",
          f"sanity: what the fit leaves by band [mN rms], this run: "
          + ", ".join(f"{lo:g}-{hi:g} Hz {rms * 1e3:.1f}" for lo, hi, rms in fb[:4])
          + f"; bench_exit_channels.txt: {', '.join(f'{v:g}' for v in ref)}",
          f"{r['n']} samples at {r['fs']:.0f} Hz; chain ell {r['ell range'][0]:.3f}-{r['ell range'][1]:.3f} m "
          f"(chain ell - reduced ell: {r['ell offset'] * 1e3:+.2f} mm mean); hinge crossings: "
          f"{r['crossings']['out']} out, {r['crossings']['in']} in",
          "",
          f"| band | rms [mN] | drive-locked % | crossings % ({r['b best']}) | state % | all three % | "
          f"cell-periodic in ell % | all three + cell-periodic % | left by all four, fitted on all samples [mN] |",
          "|---|---|---|---|---|---|---|---|---|"]
    for b in ["all"] + list(BANDS):
        ls.append(f"| {band_name(b)} | {r['rms'][b] * 1e3:.1f} | {pct(r['a'][b])} | {pct(r['b'][r['b best']][b])} | "
                  f"{pct(r['c'][b])} | {pct(r['all'][b])} | {pct(r['e'][b])} | {pct(r['all+e'][b])} | "
                  f"{r['rest rms'][b] * 1e3:.1f} |")
    ls += ["", "pairs and variants (cross-validated %, bands as above: all / " + " / ".join(band_name(b) for b in BANDS) + "):"]
    rows = [("drive harmonics (joint model's (a))", r["a harmonics"])]
    rows += [(f"crossings, impulse {v}", s) for v, s in r["b"].items()]
    rows += [(f"crossings ({r['b best']}), null: the crossing times shifted at random, median of {NULL_SHIFTS}",
              r["b null"])]
    rows += [("drive + crossings", r["a+b"]), ("drive + state", r["a+c"]), ("crossings + state", r["b+c"])]
    rows += [(f"(c') drive harmonics + the tip state's deviation from its drive-locked orbit x (1, drive harmonics "
              f"1-{FLOQUET_HARMONICS}), linear", r["c'"]), ("all three + (c')", r["all+c'"])]
    rows += [(f"cell-periodic, {k}", v) for k, v in r["e parts"].items()]
    rows += [("crossings + cell-periodic", r["b+e"])]
    ls += [f"- {name}: " + " / ".join(pct(s[b]) for b in ["all"] + list(BANDS)) for name, s in rows]
    ls += ["", f"crossing kernels (unit impulses, fitted with the drive harmonics on all samples, ridge penalty "
           f"{r['kernel penalty']:g}; lags 0-{LAG_MAX * 1e3:.0f} ms by {LAG_STEP * 1e3:.0f} ms) and the superposed-epoch "
           "means after the crossings: peak [mN] at lag [ms], decay to 1/e of the peak [ms]"]
    for k in ("out", "in"):
        (pk, lg, dc) = r["kernel"][k]
        (e1, e2, s1, s2, noise) = r["epoch"][k]
        ls.append(f"- {k}: kernel {pk * 1e3:+.2f} mN at {lg * 1e3:.0f} ms, decay {dc * 1e3:.0f} ms; epoch mean of the "
                  f"signal {e1[0] * 1e3:+.2f} mN at {e1[1] * 1e3:.0f} ms, decay {e1[2] * 1e3:.0f} ms (rms over the epoch "
                  f"{s1 * 1e3:.2f} mN); less the drive-locked mean {e2[0] * 1e3:+.2f} mN at {e2[1] * 1e3:.0f} ms, "
                  f"decay {e2[2] * 1e3:.0f} ms (rms {s2 * 1e3:.2f} mN; chance level of its peak, random shifts of the "
                  f"crossing times: {noise * 1e3:.2f} mN)")
    for name, pk in (("the signal", r["peaks"]), ("what all four leave (fitted on all samples)", r["peaks rest"])):
        ls.append(f"spectral peaks of {name} (f [Hz], cycles per drive period, rms [mN]): "
                  + "; ".join(f"{f:.3f} Hz, {f / freq:.3f}, {a * 1e3:.1f}" for f, a in pk))
    ls.append("spectral peaks of the chain's ell (f [Hz], cycles per drive period, rms [mm]): "
              + "; ".join(f"{f:.3f} Hz, {f / freq:.3f}, {a * 1e3:.2f}" for f, a in r["ell peaks"]))
    ls.append("the two folds (scored on the second half / on the first half), cell-periodic: "
              + ", ".join(f"{band_name(b)} {pct(r['e']['folds'][b][0])} / {pct(r['e']['folds'][b][1])}"
                          for b in ["all"] + list(BANDS))
              + f"; crossings ({r['b best']}): "
              + ", ".join(f"{band_name(b)} {pct(r['b'][r['b best']]['folds'][b][0])} / "
                          f"{pct(r['b'][r['b best']]['folds'][b][1])}" for b in ["all"] + list(BANDS)))
    ls.append("")
    return ls


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", choices=list(CONTACTS), action="append")
    a = ap.parse_args(argv)
    lines = [f"what the exit-force fit leaves (light rod, u_amp = 5 mm, {FIT_FREQ:g} Hz, {FIT_SECONDS:g} s from the "
             f"reduced orbit + {DY * 1e3:g} mm, first {SKIP:g} s skipped; 5 mm cells, against the reduced model with the "
             f"flare), low-passed below {F_CUT:g} Hz; fractions of each band's variance explained, cross-validated over "
             f"the two halves (fit on one, scored on the other less {MARGIN:g} s at the split, both ways, the mean; "
             f"<= 0: no prediction). (a) mean over {PHASE_BINS} drive-phase bins; (b) FIR kernels (0-{LAG_MAX * 1e3:.0f} ms, "
             f"{LAG_STEP * 1e3:.0f} ms hats) on the hinge crossings of the chain's ell, out and in, best impulse variant; "
             f"(c) degree <= {POLY_DEGREE} polynomial in (ell - mean, ell', theta_L), times sign(ell') too, and the lateral "
             f"tip velocity; all three: (a) as drive harmonics <= {F_CUT:g} Hz, (b), (c) backfitted together; cell-periodic "
             f"(beyond the brief): harmonics 1-{CELL_HARMONICS} of 2 pi ell / ds times 1, M^2/2B, sign(ell'), "
             "sign(ell') M^2/2B; ridge least squares throughout, penalties by cross-validation inside the train half, "
             "the regressors low-passed like the signal", ""]
    results = {}
    for contact in (a.only or CONTACTS):
        d = series(contact)
        if str(d["outcome"]) != "sustained":
            lines += [f"## {contact}: the chain's run did not stay up ({d['outcome']}); no analysis", ""]
            continue
        fb = d["fit_residual_bands"]
        print(f"{contact}: fit's band rms [mN] {', '.join(f'{v * 1e3:.1f}' for v in fb[:4, 2])} "
              f"(bench_exit_channels.txt: {', '.join(f'{v:g}' for v in CONTACTS[contact][3])})", flush=True)
        r = analyse(d)
        results[contact] = r
        lines += report(contact, d, r)
        print("\n".join(lines[-30:]), flush=True)
    if len(results) == len(CONTACTS):
        lines += findings(results)
    return lines


def _b(s: dict) -> str:
    """'all / bands' percentages of a score dict."""
    return " / ".join(pct(s[b]) for b in ["all"] + list(BANDS))


FLOQ = "c'"


def findings(res: dict) -> list:
    """The findings, from the measured numbers."""
    d, s = res["tc2e-4"], res["tc5e-5"]
    bands = "all < 25 Hz / " + " / ".join(band_name(b) for b in BANDS)
    pk = lambda r, key: ", ".join(f"{f:.3f} Hz ({f / FIT_FREQ:.3f} per period)" for f, _ in r[key])
    return ["## findings",
            f"Percentages below are cross-validated fractions of variance, {bands}.",
            f"Nothing locked to the drive phase and no smooth function of the tip state predicts what the fit leaves: "
            f"drive-phase bin means {_b(d['a'])} (tc2e-4) and {_b(s['a'])} (tc5e-5); degree-3 state polynomial "
            f"{_b(d['c'])} and {_b(s['c'])}; the state's deviation from its drive-locked orbit with drive-periodic "
            f"coefficients {_b(d[FLOQ])} and {_b(s[FLOQ])}.",
            f"Impulse responses to the hinge crossings add little: best variant {_b(d['b'][d['b best']])} at tc2e-4 "
            f"(shifted-time null {_b(d['b null'])}) and {_b(s['b'][s['b best']])} at tc5e-5 (null {_b(s['b null'])}). "
            f"The epoch means after a crossing, less the drive-locked mean, peak at "
            f"{d['epoch']['out'][1][0] * 1e3:+.1f} mN (out) / {d['epoch']['in'][1][0] * 1e3:+.1f} mN (in) at tc2e-4 "
            f"(chance {d['epoch']['out'][4] * 1e3:.1f} / {d['epoch']['in'][4] * 1e3:.1f} mN) and "
            f"{s['epoch']['out'][1][0] * 1e3:+.1f} / {s['epoch']['in'][1][0] * 1e3:+.1f} mN at tc5e-5 "
            f"(chance {s['epoch']['out'][4] * 1e3:.1f} / {s['epoch']['in'][4] * 1e3:.1f} mN), against a signal of "
            f"{d['rms']['all'] * 1e3:.1f} / {s['rms']['all'] * 1e3:.1f} mN rms.",
            f"A force periodic in the chain's ell with the cell's period, beyond the fit's one-sinusoid ripple, is the "
            f"largest part found: {_b(d['e'])} at tc2e-4, {_b(s['e'])} at tc5e-5 (the 0.2-1.5 Hz band's two folds "
            f"differ widely, {pct(d['e']['folds'][BANDS[0]][0])} / {pct(d['e']['folds'][BANDS[0]][1])} and "
            f"{pct(s['e']['folds'][BANDS[0]][0])} / {pct(s['e']['folds'][BANDS[0]][1])}: few independent samples "
            f"there). At tc2e-4 its cell harmonics 2-{CELL_HARMONICS} and its direction dependence both count "
            f"(k = 1 alone with weights 1, M^2/2B: {_b(d['e parts']['k = 1, weights 1 and M^2/2B'])}; k = 1-"
            f"{CELL_HARMONICS} without direction: "
            f"{_b(d['e parts'][f'k = 1-{CELL_HARMONICS}, weights 1 and M^2/2B (no direction)'])}); at tc5e-5 "
            f"the first harmonic carries it ({_b(s['e parts']['k = 1, weights 1 and M^2/2B'])}).",
            f"What all four leave: {d['rest rms']['all'] * 1e3:.1f} of {d['rms']['all'] * 1e3:.1f} mN at tc2e-4, "
            f"its peaks at {pk(d, 'peaks rest')}; {s['rest rms']['all'] * 1e3:.1f} of {s['rms']['all'] * 1e3:.1f} mN "
            f"at tc5e-5, its peaks at {pk(s, 'peaks rest')}, beside the chain's ell's peaks at {pk(s, 'ell peaks')}.",
            ""]


if __name__ == "__main__":
    out = main()
    if "--only" not in sys.argv:
        (HERE / "bench_exit_residual.txt").write_text("\n".join(out) + "\n")
