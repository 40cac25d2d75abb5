"""Which degree of freedom of the chain carries what the exit-force fit leaves (``left``)?

``bench_exit_residual.txt`` finds that at the stiffest contact (tc5e-5: guide solref (5e-5, 1.0), h = 2.5e-5 s)
nothing that is a function of the tip's state, the drive phase or the hinge crossings explains what
:func:`reduced.detent.fit_exit_force` leaves below 25 Hz (28.9 of 32.2 mN rms remain). This benchmark reruns the
same chain run (bench_exit_channels' ``chain(solref, h)``, LIGHT at 2.5 Hz, 30 s from
``perturbed_orbit_state(params, 3e-3, origin="exit_force")``, 400 samples per period) with a
``sample_callback`` (mjsim.simulate.run_mujoco's own hook: it only reads MjData, so the run is the engine's own
run; checked against bench_exit_residual's stored ell and tip, to rounding) that records, per sample, the
chain's internal state: every node's position relative to the exit (lateral x, axial z), every hinge angle
and rate, the slide's rate, and every guide-rod contact (height, lateral position, its force's axial and
lateral parts on the rod). From these it builds candidate groups of regressors:

(a) lateral offset of the rod from the guide's centre line at fixed arc stations 1-6 fine cells below the exit
    (linear interpolation between nodes: Eulerian stations, continuous across hinge passages) and their rates;
(b) the segment angles (chord angle from the axis) at arc stations -6..+6 fine cells about the exit (Eulerian,
    interpolated), and the curvature (hinge angle / dual) at the same stations;
(c) contacts: number of loaded guide contacts (fn > 1e-4 N), height of the highest loaded one above the exit,
    the axial and lateral contact forces summed over the rod inside the guide (z < 0) and over the flare
    (z >= 0) separately, and the left/right-wall split of the lateral force;
(d) the free part's shape mismatch: the chain's tip rotation minus the reduced family's theta_L at the same tip
    position (``exit_force_series``' theta_tip), the free part's lateral deviation from the reduced elastica
    through the same tip at s/ell = 1/4, 1/2, 3/4 (normal to the elastica), its projection on sin(pi s/ell)
    (the lowest clamped-pinned-like shape of a deviation that vanishes at both ends), and the deviation's rate.

(e, beyond the brief) the tip's lateral force balance against the family's, R_x, and the lateral absolute
    tip acceleration.

Every variable v enters as v, v sign(x_tip) and v^2: the axial force is even under the mirror x -> -x and most
of these quantities are odd, so a regression linear in them finds nothing whatever carries the signal (a first
pass linear in v found <= 0 % for (a), (b), (d)). A narrowing table fits subsets of the stations of (b). A
decomposition without fitting splits ``left`` exactly into D_perp + E_perp: D = the guide's axial contact force
on the rod less the reduced family's F_y(x, y) (the exit's share), E = R - D (the free rod's and the tip's share),
each with the fit's regressors projected out as reduced.detent's fit does for R.

``left`` is ``exit_force_series(res, LIGHT.replace(freq=2.5), DS, flare=Flare(), skip=2.0).left`` (as in
bench_exit_residual), low-passed below 25 Hz; each group (regressors standardised, low-passed alike, each at
lags 0, 20, 50, 100, 200 ms, causal: the variable at t - lag) is fitted by ridge (bench_exit_residual.ridge_fit,
penalty by an inner 2-fold cross-validation) on one half of the samples and scored on the other (less 2 s at the
split), both ways, mean; the fraction of variance explained per band (bench_exit_residual.scores). Beside the
groups, the magnitude-squared coherence between ``left`` and each single variable (Welch, 4 s Hann segments) at
``left``'s spectral peaks, and the plain correlation of the band-passed pair around each peak.

Run: ``PYTHONPATH=.:benchmarks python benchmarks/bench_exit_hidden.py [--only tc5e-5]``; output
benchmarks/bench_exit_hidden.txt (``--only``: one contact, printed, the .txt left as it is). The chain's
arrays are stored in benchmarks/results/bench_exit_hidden/<contact>.npz and reused when present (one 30 s
chain run per contact, 4-6 min each here, one at a time; the analysis of both takes 4-12 min).
The findings at the end of the .txt are text written from the stored runs (the same runs give the same tables).
"""
import argparse
import math
import sys
from pathlib import Path

import mujoco
import numpy as np
from scipy import signal as sps

from reduced.detent import exit_force_series
from reduced.flare import Flare
from reduced.floquet import perturbed_orbit_state
from reduced import elastica

from bench_exit_channels import DS, FIT_FREQ, FIT_SECONDS, LIGHT, chain
from bench_exit_residual import (BANDS, F_CUT, CONTACTS, SKIP, DY, bandpass, folds, lowpass, regress, scores,
                                 fit_blocks, stored)

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_exit_hidden"
REF = HERE / "results" / "bench_exit_residual"
MAX_CONTACTS = 24
FLOOR = 1e-4          # [N] a loaded contact (mjsim.simulation.CONTACT_FORCE_FLOOR)


# ---------------------------------------------------------------------------------------------- recording

class Recorder:
    """sample_callback for run_mujoco: reads MjData at every output sample, changes nothing."""

    def __init__(self):
        self.rows = {k: [] for k in ("t", "ell", "node_x", "node_z", "hinge_q", "hinge_qd", "slide_qd",
                                     "con_z", "con_x", "con_fa", "con_fl", "con_fn")}
        self.n_nodes = None
        self.n_hinges = None
        self.node_s = None
        self.hinge_s = None
        self.hinge_dual = None

    def __call__(self, sim):
        d, b = sim.d, sim.built
        if self.n_nodes is None:
            self.n_nodes, self.n_hinges = len(b.node_geoms), len(b.hinge_qpos)
            L = b.params.rod_length
            self.node_s = np.asarray(b.node_s[-self.n_nodes:], float) - L       # from the tip (<= 0)
            self.hinge_s = np.asarray(b.hinge_s[-self.n_hinges:], float) - L
            self.hinge_dual = np.asarray(b.hinge_dual[-self.n_hinges:], float)
        ex = d.site_xpos[b.exit_site]
        g = d.geom_xpos[b.node_geoms[-self.n_nodes:]]
        r = self.rows
        r["t"].append(float(d.time))
        r["ell"].append(sim.ell)
        r["node_x"].append(g[:, 0] - ex[0])
        r["node_z"].append(g[:, 2] - ex[2])
        r["hinge_q"].append(d.qpos[b.hinge_qpos[-self.n_hinges:]].copy())
        r["hinge_qd"].append(d.qvel[b.hinge_dof[-self.n_hinges:]].astype(np.float32))
        r["slide_qd"].append(float(d.qvel[b.slide_dof]))
        cz, cx, fa, fl, fn = (np.full(MAX_CONTACTS, np.nan) for _ in range(5))
        if d.ncon:
            con = d.contact
            gg = con.geom
            sgn = sim._sign_table[gg[:, 0], gg[:, 1]]
            adr = con.efc_address
            use = np.flatnonzero((sgn != 0.0) & (adr >= 0))[:MAX_CONTACTS]
            if use.size:
                f = d.efc_force[adr[use]]
                s = sgn[use] * f
                fr = con.frame[use]
                k = use.size
                cz[:k] = con.pos[use, 2] - ex[2]
                cx[:k] = con.pos[use, 0] - ex[0]
                fa[:k] = s * fr[:, 2]
                fl[:k] = s * fr[:, 0]
                fn[:k] = f
        for k, v in (("con_z", cz), ("con_x", cx), ("con_fa", fa), ("con_fl", fl), ("con_fn", fn)):
            r[k].append(v)

    def arrays(self) -> dict:
        out = {k: np.asarray(v) for k, v in self.rows.items()}
        out.update(node_s=self.node_s, hinge_s=self.hinge_s, hinge_dual=self.hinge_dual)
        return out


def simulate(contact: str) -> dict:
    _, solref, h, _ = CONTACTS[contact]
    params = LIGHT.replace(freq=FIT_FREQ)
    rec = Recorder()
    res = chain(solref, h).run(params, FIT_SECONDS, perturbed_orbit_state(params, DY, origin="exit_force"),
                               sample_callback=rec)
    out = rec.arrays()
    out.update(outcome=np.array(res.outcome), res_t=np.asarray(res.t), res_ell=np.asarray(res.ell),
               res_theta=np.asarray(res.theta_tip), res_x=np.asarray(res.x_tip), res_y=np.asarray(res.y_tip),
               res_vx=np.asarray(res.extra["vx_tip"]), res_vy=np.asarray(res.extra["vy_tip"]),
               res_axial=np.asarray(res.extra["axial_contact_force"]),
               res_lateral=np.asarray(res.extra["lateral_contact_force"]),
               res_exit_height=np.asarray(res.extra["exit_contact_height"]),
               wall_time=np.array(res.metadata["wall_time"]))
    return out


def series(contact: str) -> dict:
    """The recorded run of ``contact``, simulated and stored first where absent."""
    return stored(STORE / f"{contact}.npz", lambda: simulate(contact))


class _Res:
    """The minimal SimulationResult exit_force_series reads."""

    def __init__(self, d):
        self.t, self.x_tip, self.y_tip = d["res_t"], d["res_x"], d["res_y"]
        self.extra = {"vx_tip": d["res_vx"], "vy_tip": d["res_vy"]}


# ---------------------------------------------------------------------------------------------- candidates

STATIONS_IN = np.arange(1, 7)          # fine cells (DS) below the exit
STATIONS_PM = np.arange(-6, 7)         # fine cells about the exit
LAGS = (0.0, 0.02, 0.05, 0.1, 0.2)     # [s]
REL = (0.25, 0.5, 0.75)                # s / ell on the free part


def _interp_rows(sig: np.ndarray, val: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Per row: val(sig) linearly interpolated at the stations ``at`` (sig increasing along axis 1)."""
    return np.array([np.interp(at, s, v) for s, v in zip(sig, val)])


def rate(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.gradient(v, t, axis=0)


def candidates(d: dict, s, keep: np.ndarray) -> dict:
    """group -> (names, columns [n x k]) on the kept samples."""
    t = d["t"][keep]
    ell = d["ell"][keep]
    nx, nz = d["node_x"][keep], d["node_z"][keep]
    sig_n = ell[:, None] + d["node_s"][None, :]            # node arc length from the exit
    groups = {}
    # (a) lateral offsets below the exit
    off = _interp_rows(sig_n, nx, -DS * STATIONS_IN)
    names = [f"x({-k}ds)" for k in STATIONS_IN]
    groups["a lateral offset inside"] = (names + [f"d/dt {n}" for n in names], np.column_stack([off, rate(off, t)]))
    # (b) segment angles and curvature at Eulerian stations; Lagrangian hinge angles about the exit
    phi = np.arctan2(np.diff(nx, axis=1), np.diff(nz, axis=1))
    sig_mid = 0.5 * (sig_n[:, 1:] + sig_n[:, :-1])
    ang = _interp_rows(sig_mid, phi, DS * STATIONS_PM)
    sig_h = ell[:, None] + d["hinge_s"][None, :]
    q = d["hinge_q"][keep]
    kap = _interp_rows(sig_h, q / d["hinge_dual"][None, :], DS * STATIONS_PM)
    groups["b segment angle, Eulerian"] = ([f"phi({k}ds)" for k in STATIONS_PM], ang)
    groups["b curvature, Eulerian"] = ([f"kappa({k}ds)" for k in STATIONS_PM], kap)
    j0 = np.argmax(sig_h > 0, axis=1)                      # first hinge outside
    idx = np.clip(j0[:, None] + np.arange(-6, 6)[None, :], 0, q.shape[1] - 1)
    lag_q = np.take_along_axis(q, idx, axis=1)
    groups["b hinge angles +-6 about the exit, Lagrangian"] = ([f"q[j0{k:+d}]" for k in range(-6, 6)], lag_q)
    # (c) contacts
    cz, cx, fa, fl, fn = (d[k][keep] for k in ("con_z", "con_x", "con_fa", "con_fl", "con_fn"))
    fa0, fl0, fn0 = (np.nan_to_num(v) for v in (fa, fl, fn))
    loaded = fn0 > FLOOR
    inside, flare = np.nan_to_num(cz, nan=1.0) < 0, np.nan_to_num(cz, nan=-1.0) >= 0
    n_loaded = loaded.sum(axis=1).astype(float)
    top = np.where(loaded, np.nan_to_num(cz, nan=-np.inf), -np.inf).max(axis=1)
    top = np.where(np.isfinite(top), top, np.nanmin(np.where(np.isfinite(top), top, np.nan)))
    w = np.where(loaded, fn0, 0.0)
    centroid = (w * np.nan_to_num(cz)).sum(axis=1) / np.maximum(w.sum(axis=1), 1e-12)
    couple = (fl0 * np.nan_to_num(cz)).sum(axis=1)         # moment of the lateral forces about the exit
    cols = dict(n_loaded=n_loaded, top_height=top, load_centroid_height=centroid,
                axial_inside=(fa0 * inside).sum(1), axial_flare=(fa0 * flare).sum(1),
                lateral_inside=(fl0 * inside).sum(1), lateral_flare=(fl0 * flare).sum(1),
                lateral_left_wall=(fl0 * (np.nan_to_num(cx) < 0)).sum(1),
                lateral_right_wall=(fl0 * (np.nan_to_num(cx) > 0)).sum(1),
                lateral_couple_about_exit=couple)
    geo = ["n_loaded", "top_height", "load_centroid_height", "lateral_inside", "lateral_flare",
           "lateral_left_wall", "lateral_right_wall", "lateral_couple_about_exit"]
    groups["c contacts, all"] = (list(cols), np.column_stack(list(cols.values())))
    # the walls' two sides combined: the squeeze (both walls pressing: a pinch, a couple held inside) and the net
    lw, rw = cols["lateral_left_wall"], cols["lateral_right_wall"]
    groups["c' wall squeeze and net"] = (["wall squeeze (left - right)/2", "wall net lateral (left + right)"],
                                         np.column_stack([0.5 * (lw - rw), lw + rw]))
    groups["c' wall squeeze alone"] = (["wall squeeze (left - right)/2"], 0.5 * (lw - rw)[:, None])
    groups["c' the couple of the lateral contact forces about the exit alone"] = (
        ["lateral_couple_about_exit"], couple[:, None])
    groups["c contacts without the axial sums"] = (geo, np.column_stack([cols[k] for k in geo]))
    # (d) the free part's shape against the reduced elastica through the same tip
    B = LIGHT.bending_stiffness
    x_tip, y_tip = d["res_x"][keep], d["res_y"][keep]
    dth = d["res_theta"][keep] - s.theta_tip
    dev = np.zeros((t.size, len(REL)))
    amp1 = np.zeros(t.size)
    for i in range(t.size):
        out = sig_n[i] > 0
        sg = sig_n[i][out]
        ell_e = elastica.tip_state(x_tip[i], y_tip[i], B).ell     # the elastica's own ell, scaled to the chain's
        sh = elastica.rod_shape(x_tip[i], y_tip[i], B, s=np.clip(sg * ell_e / ell[i], 0.0, ell_e))
        th = sh["theta"]
        nrm = (nx[i][out] - sh["x"]) * np.cos(th) - (nz[i][out] - sh["y"]) * np.sin(th)
        u = sg / ell[i]
        dev[i] = np.interp(REL, u, nrm)
        amp1[i] = 2.0 * np.trapezoid(nrm * np.sin(np.pi * u), u) if hasattr(np, "trapezoid") else \
            2.0 * np.trapz(nrm * np.sin(np.pi * u), u)
    dnames = ["theta_chain - theta_L"] + [f"dev(s/ell={r:g})" for r in REL] + ["sin-mode amplitude"]
    dc = np.column_stack([dth, dev, amp1])
    groups["d free-part shape mismatch"] = (dnames + [f"d/dt {n}" for n in dnames], np.column_stack([dc, rate(dc, t)]))
    # (e, beyond the brief) the tip's lateral force balance against the reduced model: the lateral twin of
    # the axial residual, R_x = m_lat (x'' + u_g'') + c (x' + u_g') - F_x(x, y) (F_x the family's force with
    # the flare), and the lateral absolute acceleration alone
    from reduced import dynamics as dyn
    p = LIGHT.replace(freq=FIT_FREQ)
    values, slopes, d_alpha, alpha_max = dyn._table_arrays()
    fl = Flare().as_array()
    vx, vy = d["res_vx"][keep], d["res_vy"][keep]
    fx = np.array([-dyn._tip_force(x_tip[i], y_tip[i], B, values, slopes, d_alpha, alpha_max, fl)[0]
                   for i in range(t.size)])
    m0, m1 = p.lateral_mass_coefficients
    u_dot = -p.u_amp * p.omega * np.sin(p.omega * t)
    u_ddot = -p.u_amp * p.omega ** 2 * np.cos(p.omega * t)
    c = 2.0 * p.zeta * np.sqrt(3.0 * p.lateral_mass(0.0) * B / s.ell ** 3)
    acc = np.gradient(vx, t) + u_ddot
    rx = (m0 + m1 * s.ell) * acc + c * (vx + u_dot) - fx
    groups["e lateral tip residual R_x"] = (["R_x"], rx[:, None])
    groups["e lateral absolute tip acceleration"] = (["x'' + u_g''"], acc[:, None])
    return groups


def even(X: np.ndarray, sgn: np.ndarray) -> np.ndarray:
    """Each column v (standardised) as v, v sign(x_tip) and v^2: the axial force is even under the mirror
    x -> -x, most of the chain's lateral quantities (offsets, angles, curvatures, lateral forces) are odd, so a
    linear regression on them alone could only find the odd part of the signal (none)."""
    Z = (X - X.mean(0)) / np.where(X.std(0) > 0, X.std(0), 1.0)
    return np.column_stack([Z, Z * sgn[:, None], Z * Z])


def lagged(X: np.ndarray, fs: float, lags=LAGS) -> np.ndarray:
    """Columns of X at t - lag for each lag (the first samples repeat the first row)."""
    out = []
    for lag in lags:
        k = int(round(lag * fs))
        Y = np.empty_like(X)
        Y[k:] = X[:X.shape[0] - k]
        Y[:k] = X[:1]
        out.append(Y)
    return np.column_stack(out)


# ------------------------------------------------------------------------------------------------ analysis

def pct(v: float) -> str:
    return f"{100 * v:.0f}" if v > -9.995 else "< -999"


def coherence_at(x, v, fs, freqs, nper):
    f, c = sps.coherence(x, v, fs=fs, nperseg=nper)
    return [float(c[np.argmin(np.abs(f - f0))]) for f0 in freqs]


FORMS = ("v", "v sgn", "v^2")
ANG, KAP = "b segment angle, Eulerian", "b curvature, Eulerian"
NARROW = (("segment angle, stations -6..-1 ds (inside)", ANG, range(-6, 0)),
          ("segment angle, stations 0..6 ds (the free part's first 30 mm)", ANG, range(0, 7)),
          ("segment angle, stations -2..2 ds", ANG, range(-2, 3)),
          ("segment angle, stations -1..1 ds", ANG, range(-1, 2)),
          ("segment angle, station -1 ds alone", ANG, [-1]),
          ("segment angle, station 0 alone", ANG, [0]),
          ("segment angle, station +1 ds alone", ANG, [1]),
          ("curvature, stations -6..-1 ds (inside)", KAP, range(-6, 0)),
          ("curvature, stations 1..6 ds", KAP, range(1, 7)),
          ("curvature, stations -1..1 ds", KAP, range(-1, 2)),
          ("curvature, station 0 alone", KAP, [0]))


def fit_design(d: dict, s, keep: np.ndarray) -> np.ndarray:
    """The regressors of reduced.detent.fit_exit_force (smooth part, drag, ripple), rebuilt from the series."""
    from reduced import dynamics as dyn
    x_, y_ = d["res_x"][keep], d["res_y"][keep]
    ell0 = dyn.family_ell(x_, y_)
    fe, theta, n = s.configurational_force, s.theta_tip, s.t.size
    q, xi = theta ** 2, (ell0 - ell0.mean()) / 0.01
    smooth = [fe * xi ** i * q ** j for i in range(3) for j in range(3 - i)] + [np.ones(n)]
    drag = [s.ell_dot, s.ell_dot * q]
    th = np.abs(theta)
    edges = np.quantile(th, [0.0, 0.25, 0.5, 0.75, 1.0])
    band = np.clip(np.searchsorted(edges[1:-1], th, side="right"), 0, 3)
    phi = 2.0 * math.pi * s.ell / DS
    ripple = []
    for b in range(4):
        w = (band == b) * fe
        ripple += [w * np.sin(phi), w * np.cos(phi)]
    return np.column_stack(smooth + drag + ripple)


def decomposition(d: dict, s, keep: np.ndarray, fs: float, x: np.ndarray) -> dict:
    from reduced import dynamics as dyn
    B = LIGHT.bending_stiffness
    values, slopes, d_alpha, alpha_max = dyn._table_arrays()
    fl = Flare().as_array()
    x_, y_ = d["res_x"][keep], d["res_y"][keep]
    fy = np.array([-dyn._tip_force(x_[i], y_[i], B, values, slopes, d_alpha, alpha_max, fl)[1]
                   for i in range(x_.size)])
    X = fit_design(d, s, keep)
    perp = lambda v: v - X @ np.linalg.lstsq(X, v, rcond=None)[0]
    out = {"recon": float(np.max(np.abs(perp(s.residual) - s.left)))}
    D = d["res_axial"][keep] - fy
    E = s.residual - D
    parts = {"D": lowpass(perp(D) - perp(D).mean(), fs), "E": lowpass(perp(E) - perp(E).mean(), fs)}
    for key in ["all"] + list(BANDS):
        bp = (lambda v: v) if key == "all" else (lambda v: bandpass(v, fs, *key))
        xb = bp(x)
        out[key] = {k: (float(bp(v).std()), float(1 - np.var(xb - bp(v)) / np.var(xb)),
                        float(np.corrcoef(xb, bp(v))[0, 1])) for k, v in parts.items()}
        out[key]["left"] = float(xb.std())
    return out


BACKFIT = ("a lateral offset inside", "b segment angle, Eulerian", "b curvature, Eulerian", "c contacts, all",
           "d free-part shape mismatch")


def analyse(contact: str) -> dict:
    d = series(contact)
    if str(d["outcome"]) != "sustained":
        return {"outcome": str(d["outcome"])}
    params = LIGHT.replace(freq=FIT_FREQ)
    s = exit_force_series(_Res(d), params, DS, flare=Flare(), skip=SKIP)
    keep = d["res_t"] >= d["res_t"][0] + SKIP
    r = {"contact": contact, "n": int(keep.sum()), "wall": float(d["wall_time"])}
    # the run against the engine's own (bench_exit_residual's stored run)
    ref = REF / f"{contact}.npz"
    if ref.exists():
        with np.load(ref) as z:
            r["check"] = dict(ell=float(np.max(np.abs(z["ell_chain"] - d["res_ell"][keep]))),
                              x=float(np.max(np.abs(z["x_tip"] - d["res_x"][keep]))),
                              y=float(np.max(np.abs(z["y_tip"] - d["res_y"][keep]))),
                              left=float(np.max(np.abs(z["left"] - s.left))))
    r["check rec"] = float(np.max(np.abs(d["t"] - d["res_t"]))), float(np.max(np.abs(d["ell"] - d["res_ell"])))
    t = d["res_t"][keep]
    fs = 1.0 / float(np.median(np.diff(t)))
    x = lowpass(s.left - s.left.mean(), fs)
    fm = folds(x.size, fs)
    r["rms"] = {"all": float(x.std())} | {b: float(bandpass(x, fs, *b).std()) for b in BANDS}
    groups = candidates(d, s, keep)
    sgn = np.sign(d["res_x"][keep])
    r["groups"], r["single"], blocks = {}, {}, []
    for g, (names, X) in groups.items():
        X = even(X, sgn)
        XL = lowpass(X - X.mean(0), fs)
        r["groups"][g] = scores(x, regress(x, lagged(XL, fs), fm), fs, fm)
        r["groups"][g]["n_vars"] = len(names)
        if g in BACKFIT:
            blocks.append(lagged(XL, fs))
        for j, nm in enumerate(names):
            if any(k[1] == nm for k in r["single"]):
                continue
            cols = XL[:, [j, j + len(names), j + 2 * len(names)]]
            r["single"][(g, nm)] = (scores(x, regress(x, lagged(cols, fs), fm), fs, fm), cols)
        print(f"  {g}: {pct(r['groups'][g]['all'])} %", flush=True)
    # narrowing: which stations of the segment angle and the curvature carry it, lags 0-200 ms and lag 0 alone
    r["narrow"] = {}
    st = list(STATIONS_PM)
    for lab, key, sel in NARROW:
        X = even(groups[key][1][:, [st.index(k) for k in sel]], sgn)
        XL = lowpass(X - X.mean(0), fs)
        r["narrow"][lab] = (scores(x, regress(x, lagged(XL, fs), fm), fs, fm),
                            scores(x, regress(x, XL, fm), fs, fm))
    r["groups"]["all groups (a, b Eulerian, c all, d), backfitted"] = scores(
        x, [fit_blocks(x, blocks, tr) for tr, _ in fm], fs, fm)
    noax = [b for b, g in zip(blocks, [g for g in groups if g in BACKFIT]) if g != "c contacts, all"]
    geo_names, geo_X = groups["c contacts without the axial sums"]
    geo_X = even(geo_X, sgn)
    noax.append(lagged(lowpass(geo_X - geo_X.mean(0), fs), fs))
    r["groups"]["all groups without the axial contact sums, backfitted"] = scores(
        x, [fit_blocks(x, noax, tr) for tr, _ in fm], fs, fm)
    # spectral peaks of left and coherence with each single variable
    from bench_exit_residual import spectral_peaks
    r["peaks"] = spectral_peaks(x, fs)
    pf = [f for f, _ in r["peaks"]]
    nper = int(4 * fs)
    rng = np.random.default_rng(0)
    coh, null = {}, []
    r["peak corr"] = {}
    for key, (_, V) in r["single"].items():
        cs = np.array([coherence_at(x, V[:, i], fs, pf, nper) for i in range(3)])
        best = np.argmax(cs, axis=0)
        coh[key] = [(float(cs[b, i]), FORMS[b]) for i, b in enumerate(best)]
        null.append(coherence_at(x, np.roll(V[:, 0], int(rng.integers(3 * nper, x.size - 3 * nper))), fs, pf, nper))
        r["peak corr"][key] = [float(np.corrcoef(bandpass(x, fs, max(f - 0.25, 0.1), f + 0.25),
                                                 bandpass(V[:, b], fs, max(f - 0.25, 0.1), f + 0.25))[0, 1])
                               for f, b in zip(pf, best)]
    r["coh"], r["coh null"] = coh, np.median(np.array(null), axis=0)
    # the decomposition: left = D_perp + E_perp, D = the guide's axial contact force on the rod less the
    # family's F_y(x, y) (the exit's share), E = R - D (the free rod's and the tip's share), each with the fit's
    # regressors projected out as the fit does for R (exact: the fit is linear least squares)
    r["decomposition"] = decomposition(d, s, keep, fs, x)
    # the identity check: the axial contact force against left
    ax = lowpass(d["res_axial"][keep] - d["res_axial"][keep].mean(), fs)
    r["axial corr"] = float(np.corrcoef(x, ax)[0, 1])
    return r


def band_name(b) -> str:
    return f"{b[0]:g}-{b[1]:g} Hz" if b != "all" else f"all < {F_CUT:g} Hz"


def report(r: dict) -> list:
    c = r["contact"]
    ls = [f"## {c}: {CONTACTS[c][0]}"]
    if "check" in r:
        ch = r["check"]
        ls.append(f"this run against bench_exit_residual's stored run (the engine's own, no callback): max |d ell| "
                  f"{ch['ell']:.1e} m, |d x_tip| {ch['x']:.1e} m, |d y_tip| {ch['y']:.1e} m, |d left| {ch['left']:.1e} N; "
                  f"recorder vs result: |d t| {r['check rec'][0]:.1e} s, |d ell| {r['check rec'][1]:.1e} m; "
                  f"wall time {r['wall']:.0f} s")
    ls.append(f"{r['n']} samples; left below {F_CUT:g} Hz: {r['rms']['all'] * 1e3:.1f} mN rms ("
              + ", ".join(f"{band_name(b)} {r['rms'][b] * 1e3:.1f}" for b in BANDS) + ")")
    ls += ["", "each variable v as v, v sign(x_tip), v^2 (the axial force is even under the mirror, most lateral "
           "quantities odd), each at the 5 lags", "| group (vars) | " + " | ".join(band_name(b) for b in ["all"] + list(BANDS))
           + " | left after it [mN, all] |", "|---|" + "---|" * 6]
    for g, sc in r["groups"].items():
        nv = f" ({sc['n_vars']})" if "n_vars" in sc else ""
        ls.append(f"| {g}{nv} | " + " | ".join(pct(sc[b]) for b in ["all"] + list(BANDS))
                  + f" | {r['rms']['all'] * math.sqrt(max(1 - sc['all'], 0)) * 1e3:.1f} |")
    ls += ["", "narrowing (each variable as v, v sign(x_tip), v^2): all / " + " / ".join(band_name(b) for b in BANDS)
           + ", with the 5 lags | lag 0 alone:"]
    for lab, (a5, a0) in r["narrow"].items():
        ls.append(f"- {lab}: " + " / ".join(pct(a5[b]) for b in ["all"] + list(BANDS)) + " | "
                  + " / ".join(pct(a0[b]) for b in ["all"] + list(BANDS)))
    ls += ["", "best single variables (each as v, v sign(x_tip), v^2, with its 5 lags), cross-validated %, all / " +
           " / ".join(band_name(b) for b in BANDS) + ":"]
    top = sorted(r["single"].items(), key=lambda kv: -kv[1][0]["all"])[:12]
    for (g, nm), (sc, _) in top:
        ls.append(f"- {nm} [{g.split()[0]}]: " + " / ".join(pct(sc[b]) for b in ["all"] + list(BANDS)))
    pf = [f for f, _ in r["peaks"]]
    ls += ["", "spectral peaks of left (Hz, rms mN): " + ", ".join(f"{f:.3f} {a * 1e3:.1f}" for f, a in r["peaks"]),
           "magnitude-squared coherence (Welch, 4 s Hann segments) with left at these peaks; chance level (median "
           "over all variables circularly shifted): " + ", ".join(f"{v:.2f}" for v in r["coh null"]),
           "and the correlation of the pair band-passed to +-0.25 Hz about each peak; top 10 by mean coherence over "
           "the peaks below 5 Hz:"]
    low = [i for i, f in enumerate(pf) if f < 5]
    order = sorted(r["coh"], key=lambda k: -np.mean([r["coh"][k][i][0] for i in low]) if low else 0)[:10]
    ls.append("| variable | " + " | ".join(f"{f:.2f} Hz coh / corr" for f in pf) + " |")
    ls.append("|---|" + "---|" * len(pf))
    for k in order:
        ls.append(f"| {k[1]} [{k[0].split()[0]}] | " + " | ".join(
            f"{r['coh'][k][i][0]:.2f} / {r['peak corr'][k][i]:+.2f} ({r['coh'][k][i][1]})" for i in range(len(pf))) + " |")
    dc = r["decomposition"]
    ls += ["", f"correlation of left with the total axial contact force (both low-passed): {r['axial corr']:+.2f}", "",
           "decomposition, no fitting: left = D_perp + E_perp exactly (the fit's projection rebuilt: max error "
           f"{dc['recon']:.1e} N); D = the guide's axial contact force on the rod less the reduced family's F_y(x, y) "
           "with the flare (the exit's share), E = R - D = m (y'' + g) + c y' less the axial contact force (the free "
           "rod's and the tip's share); each band: rms [mN], fraction of left's variance removed by subtracting it "
           "(1 - var(left - part) / var(left)), correlation with left",
           "| band | left rms | D_perp rms | left - D_perp: removed % | corr | E_perp rms | left - E_perp: removed % | corr |",
           "|---|---|---|---|---|---|---|---|"]
    for key in ["all"] + list(BANDS):
        e = dc[key]
        ls.append(f"| {band_name(key)} | {e['left'] * 1e3:.1f} | {e['D'][0] * 1e3:.1f} | {pct(e['D'][1])} | "
                  f"{e['D'][2]:+.2f} | {e['E'][0] * 1e3:.1f} | {pct(e['E'][1])} | {e['E'][2]:+.2f} |")
    ls.append("")
    return ls


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", choices=list(CONTACTS))
    ap.add_argument("--simulate-only", nargs="*")
    a = ap.parse_args(argv)
    if a.simulate_only is not None:
        for c in a.simulate_only:
            series(c)
        return []
    lines = [f"# which chain degree of freedom carries what the exit-force fit leaves (light rod, {FIT_FREQ:g} Hz, "
             f"{FIT_SECONDS:g} s from the reduced orbit + {DY * 1e3:g} mm, {SKIP:g} s skipped, left low-passed < "
             f"{F_CUT:g} Hz; ridge, cross-validated over the two halves; each variable at lags "
             + ", ".join(f"{l * 1e3:g}" for l in LAGS) + " ms; % of each band's variance)", ""]
    for c in ([a.only] if a.only else ["tc5e-5", "tc2e-4"]):
        if not (STORE / f"{c}.npz").exists() and not a.only and c != "tc5e-5" and "--no-sim" in sys.argv:
            continue
        r = analyse(c)
        if "outcome" in r:
            lines += [f"## {c}: run {r['outcome']}", ""]
            continue
        lines += report(r)
        print("\n".join(report(r)), flush=True)
    return lines


FINDINGS = """## findings (written from the tables above; the stored runs reproduce them)
- The recorded run is the engine's own: ell, x_tip, y_tip and left equal bench_exit_residual's stored run
  exactly (max difference 0) at both contacts; the callback only reads MjData.
- Where left is made (decomposition, no fitting): at tc5e-5 it is the guide's axial contact force less the
  reduced family's F_y(x, y) at the same tip position; D_perp removes 89 % of left's variance below 25 Hz
  (94 / 92 / 91 / 85 % in the four bands, correlation +0.95), while the free rod's and the tip's share E_perp
  (10.8 mN rms) is uncorrelated with it (+0.03). The missing force is produced at the exit and reaches the tip
  quasi-statically; it is not the free part's inertia. At tc2e-4 the exit's share is smaller: 64 % (30 / 42 /
  48 / 71 %), E_perp 9.5 mN, and in 0.2-1.5 Hz E_perp correlates +0.53.
- Which degree of freedom (tc5e-5): the chain's local shape at the exit, in its mirror-even forms. The segment
  angles at the five stations -2..+2 fine cells (+-10 mm about the exit) explain 81 % at lag 0 (73 / 88 / 85 /
  74 %); stations 0..+6 (the free part's first 30 mm) 79 %; the curvature at -1..+1 66 % (but -58 % in
  0.2-1.5 Hz). No single station or scalar does: each angle or curvature alone explains <= 11 %, so it is
  a combination of the first few segments' angles (the chain's own exit kink as it sits on the flare), not
  the angle or curvature at one point. Lags add nothing (lag 0 is as good): quasi-static.
- Other candidates at tc5e-5: the contact set (heights, summed forces) 71 %, the contact set
  without the axial sums 66 %; the free part's shape mismatch (theta_chain - theta_L, deviation from the
  elastica, its sine-mode amplitude) 56 % but unstable (-259 % in 0.2-1.5 Hz); the lateral offsets inside the
  guide -22 %; the wall squeeze 5 %; the tip's lateral residual
  R_x 23 %. All groups together (backfitted) 77 % (73 / 87 / 80 / 68 %): 15.6 of 32.2 mN rms remain.
- At the peaks (tc5e-5): coherence with left 0.55-0.91 at 0.61 Hz and 0.47-0.69 at 1.07 Hz for the near-exit angles
  and curvatures and the free-part mismatch (chance 0.03-0.08), so the slow peaks ride on the same local shape.
- At tc2e-4 (default contact) the local shape explains far less: angles -2..+2 40 % with lags / 17 % at lag 0,
  angles 0..+6 38 % at lag 0; all groups together 70 % overall but -220 % in 0.2-1.5 Hz (over-fitted), 8.7 of
  15.9 mN left. There bench_exit_residual's force periodic in ell (hinge crossings) was the larger part (49 %).
- Ill-posed parts: the contact force at the flare is itself a function of where the first segments touch it,
  so "the local angles explain it" localises the hidden degree of freedom (the relative angles of the 2-5
  segments at the exit, not slaved to the tip state) but does not say what drives them. The regressors are
  strongly collinear (13 stations x 3 forms x 5 lags); individual stations' weights are not identifiable, and
  the lowest band (about 8 cycles of 0.61 Hz per 14 s half) is fragile: several groups score strongly negative there.
"""


if __name__ == "__main__":
    out = main([a for a in sys.argv[1:] if a != "--no-sim"])
    if out and "--only" not in sys.argv:
        (HERE / "bench_exit_hidden.txt").write_text("\n".join(out) + "\n" + FINDINGS)
