"""Figures in the paper's style (matplotlib, Agg backend; every function returns the saved path).

time series (Figs. twin_sol, exp_len), phase portraits with Poincare points (Figs. traj_high, oss_fft),
spectra (Figs. fft_high, oss_fft_theta), the bifurcation diagram (Figs. oss_bifurcation), the critical
curve (Fig. crit_app).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .analysis import period_averages, poincare, spectrum  # noqa: E402
from .asymptotics import asymptotics  # noqa: E402

__all__ = ["time_series", "phase_portraits", "spectra", "bifurcation", "critical_curve_plot"]

_REGIME_COLOURS = {"P": "#7fc97f", "QP": "#d9f0d3", "IN": "#f4a6a6", "EJ": "#fdd49e", "DV": "#cccccc"}


def _save(fig, path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def time_series(result, path, last_periods: int | None = None):
    """u_g(t), theta_L(t), ell(t) with the period averages ell_a^(k) (Eq. lak)."""
    f = result.params.freq
    t, ell = result.t, result.ell
    sel = slice(None)
    if last_periods is not None and len(t) > 1:
        sel = t >= t[-1] - last_periods / f
    fig, ax = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    ax[0].plot(t[sel], 1e3 * result.u_sleeve[sel], lw=0.8, color="k")
    ax[0].set_ylabel(r"$u_g$ [mm]")
    ax[1].plot(t[sel], result.theta_tip[sel], lw=0.8, color="C0")
    ax[1].set_ylabel(r"$\theta_L$ [rad]")
    ax[2].plot(t[sel], ell[sel], lw=0.8, color="C3", label=r"$\ell(t)$")
    tk, la = period_averages(t[sel], ell[sel], f)
    if len(tk):
        ax[2].plot(tk + 0.5 / f, la, ".", ms=3, color="0.3", label=r"$\ell_a^{(k)}$")
    ax[2].set_ylabel(r"$\ell$ [m]")
    ax[2].set_xlabel("t [s]")
    ax[2].legend(loc="best", fontsize=8)
    p = result.params
    fig.suptitle(f"{result.engine}: m = {p.mass:.4g} kg, B = {p.bending_stiffness:.4g} N m$^2$, "
                 f"$\\bar u_g$ = {1e3 * p.u_amp:.3g} mm, $\\bar f$ = {f:.4g} Hz, $\\zeta$ = {p.zeta:.3g} — "
                 f"{result.outcome}", fontsize=9)
    return _save(fig, path)


def phase_portraits(result, path, last_periods: int = 60):
    """Phase portraits (ell, ell') and (theta_L, theta_L') with Poincare points (blue: t = k/f; red:
    (k+1/4)/f for ell, (k+1/2)/f for theta_L), over the last periods."""
    f = result.params.freq
    t = result.t
    sel = t >= t[-1] - last_periods / f - 1e-12
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, name, sym, shift in ((axes[0], "ell", r"\ell", 0.25), (axes[1], "theta_tip", r"\theta_L", 0.5)):
        x = getattr(result, name)
        v = np.gradient(x, t)
        ax.plot(x[sel], v[sel], color="0.75", lw=0.6)
        for ph, col in ((0.0, "C0"), (shift, "C3")):
            tk, xk = poincare(t[sel], x[sel], f, ph)
            _, vk = poincare(t[sel], v[sel], f, ph)
            ax.plot(xk, vk, ".", color=col, ms=4, label=f"t = (k+{ph:g})/f")
        ax.set_xlabel(f"${sym}$")
        ax.set_ylabel(f"$\\dot{{{sym}}}$")
        ax.legend(fontsize=8)
    fig.suptitle(f"{result.engine}, f = {f:.4g} Hz", fontsize=9)
    return _save(fig, path)


def spectra(result, path, last_periods: int = 60):
    """Amplitude spectra P_ell(f/f_bar) and P_theta(f/f_bar) over the last whole periods."""
    f = result.params.freq
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for ax, name, lab in ((axes[0], "theta_tip", r"$P_{\theta_L}$ [rad]"), (axes[1], "ell", r"$P_\ell$ [m]")):
        fr, amp = spectrum(result.t, getattr(result, name), f, last_periods)
        keep = (fr > 0) & (fr <= 4)
        peak = amp[keep].max() if keep.any() else 1.0
        ax.semilogy(fr[keep], np.maximum(amp[keep], 1e-9 * peak), lw=0.8)
        ax.set_ylim(1e-9 * peak, 3 * peak)
        ax.set_xlim(0, 4)
        ax.set_xlabel(r"$f/\bar f$")
        ax.set_ylabel(lab)
    return _save(fig, path)


def bifurcation(sweep_result, path, title: str = ""):
    """ell_m^num, ell_min, ell_max against f with P/QP/IN shading, ell_m^+-, ell_c (Figs. oss_bifurcation)."""
    pts = sweep_result.points
    p = sweep_result.params
    f = np.array([q.freq for q in pts])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    order = np.argsort(f)
    if len(f) > 1:
        df = np.median(np.abs(np.diff(np.sort(f))))
    else:
        df = 0.05
    for q in pts:
        ax.axvspan(q.freq - df / 2, q.freq + df / 2, color=_REGIME_COLOURS.get(q.regime, "w"), lw=0)
    ok = np.array([q.regime in ("P", "QP") for q in pts])
    fs = f[order]
    okk = ok[order]
    for name, style in (("ell_mean", "-"), ("ell_min", "-."), ("ell_max", "-.")):
        y = np.array([getattr(q, name) for q in pts])[order]
        y = np.where(okk, y, np.nan)
        ax.plot(fs, y, "k" + style, lw=1.2 if name == "ell_mean" else 0.8,
                label={"ell_mean": r"$\ell_m^{num}$", "ell_min": r"$\ell_{min}, \ell_{max}$"}.get(name))
    grid = np.linspace(max(fs.min() - df, 1e-3), fs.max() + df, 300)
    asy = [asymptotics(p.mass, p.bending_stiffness, g, p.u_amp, p.weight_gravity) for g in grid]
    ax.plot(grid, [a.ell_m_plus for a in asy], color="C0", lw=1, label=r"$\ell_m^+$")
    ax.plot(grid, [a.ell_m_minus for a in asy], color="C3", lw=1, label=r"$\ell_m^-$")
    ax.plot(grid, [a.ell_c for a in asy], "--", color="purple", lw=1, label=r"$\ell_c$")
    if ok.any():
        inside = (grid >= fs.min()) & (grid <= fs.max())
        asy_in = [v for a, keep in zip(asy, inside) if keep for v in (a.ell_m_plus, a.ell_m_minus, a.ell_c)]
        lo = min([q.ell_min for q in pts if q.regime in ("P", "QP")] + asy_in)
        hi = max([q.ell_max for q in pts if q.regime in ("P", "QP")] + asy_in)
        pad = 0.15 * (hi - lo + 1e-3)
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlim(fs.min() - df / 2, fs.max() + df / 2)
    ax.set_xlabel(r"$\bar f$ [Hz]")
    ax.set_ylabel(r"$\ell$ [m]")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in _REGIME_COLOURS.values()]
    leg1 = ax.legend(loc="upper right", fontsize=8)
    ax.add_artist(leg1)
    ax.legend(handles, list(_REGIME_COLOURS), loc="lower left", fontsize=7, ncol=5)
    ax.set_title(title or f"m = {p.mass:.4g} kg, $\\zeta$ = {p.zeta:.3g}, $\\bar u_g$ = {1e3 * p.u_amp:.3g} mm",
                 fontsize=9)
    return _save(fig, path)


def critical_curve_plot(curve, path):
    """u_amp,cr against f (Fig. crit_app): sustained above, injection below; gaps where the model has
    no sustained start at any amplitude tried."""
    fig, ax = plt.subplots(figsize=(7, 4))
    f, u = np.asarray(curve.freqs), 1e3 * np.asarray(curve.u_critical)
    order = np.argsort(f)
    f, u = f[order], u[order]
    top = np.nanmax(1e3 * np.asarray(curve.u_starts)) if np.isfinite(curve.u_starts).any() else 10.0
    ax.plot(f, u, "r-x", label=r"$\bar u_{g,cr}$")
    ok = np.isfinite(u)
    ax.fill_between(f, np.where(ok, u, np.nan), top, where=ok, color="#d9f0d3", label="sustained")
    ax.fill_between(f, 0, np.where(ok, u, np.nan), where=ok, color="#f4a6a6", label="injection / loss")
    for fi in f[~ok]:
        ax.axvline(fi, color="0.85", lw=3, zorder=0)
    ax.set_xlabel(r"$\bar f$ [Hz]")
    ax.set_ylabel(r"$\bar u_{g,cr}$ [mm]")
    ax.set_ylim(0, top * 1.05)
    ax.set_title("grey: no sustained start found", fontsize=8)
    ax.legend(fontsize=8)
    return _save(fig, path)


def fold_plot(fold, path, *, normal_form=None, harmonic_balance=None, protocol_loss=None):
    """The orbit branch's end (:func:`reduced.floquet.orbit_fold`): its mean ell against f with the last orbit, the
    harmonic balance's fold and a protocol's loss marked; beside it, where a :class:`reduced.passage.FoldNormalForm`
    is given, the slow pair's k^2 against f and the straight line that defines the normal form."""
    ncols = 2 if normal_form is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.0 * ncols, 4.0), squeeze=False, layout="constrained")
    ax = axes[0, 0]
    f, ell = np.array(fold.path).T
    ax.plot(f, ell, "k.-", lw=1, ms=3, label="periodic orbit (Newton continuation)")
    ax.plot([fold.freq], [fold.ell_mean], "o", color="C3", label=f"branch end ({fold.end}) {fold.freq:.4f} Hz")
    if harmonic_balance is not None:
        ax.plot([harmonic_balance.freq], [harmonic_balance.ell], "s", mfc="none", color="C0",
                label=f"harmonic balance {harmonic_balance.freq:.4f} Hz")
    if protocol_loss is not None:
        ax.axvline(protocol_loss, color="C2", ls="--", lw=1, label=f"protocol loses the rod {protocol_loss:g} Hz")
    ax.set_xlabel(r"$\bar f$ [Hz]")
    ax.set_ylabel(r"mean $\ell$ over a period [m]")
    ax.legend(fontsize=7)
    if normal_form is not None:
        ax = axes[0, 1]
        nf = normal_form
        k2 = nf.slow_stiffness ** 2
        ax.plot(nf.freqs, k2, "ko", ms=4, label=r"slow pair: $k = \lambda_1\lambda_2$")
        grid = np.linspace(min(nf.freq_fold, nf.freqs.min()), max(nf.freq_fold, nf.freqs.max()), 50)
        ax.plot(grid, 4 * nf.unfolding * np.abs(grid - nf.freq_fold), "C3-", lw=1,
                label=rf"$4A|\bar f - \bar f_{{fold}}|$, A = {nf.unfolding:.3g}")
        ax.set_xlabel(r"$\bar f$ [Hz]")
        ax.set_ylabel(r"$k^2$ [s$^{-4}$]")
        ax.set_title(rf"$x'' + c x' = A(\bar f - \bar f_{{fold}}) - x^2$, c = {nf.damping_rate:.3g}/s",
                     fontsize=9)
        ax.legend(fontsize=7)
    return _save(fig, path)
