"""Validations of the MuJoCo rod against closed forms (issue 3, acceptance list).

* :func:`cantilever_static` vs :func:`elastica_cantilever`: the chain clamped at the exit under a dead
  transverse tip load P, against the exact elastica B theta'' + P cos theta = 0 (independent shooting).
* :func:`cantilever_frequency` vs :func:`euler_bernoulli_frequency`: first natural frequency with tip and
  distributed mass, 1 + cos(lam) cosh(lam) + mu lam (cos(lam) sinh(lam) - sin(lam) cosh(lam)) = 0.
* :func:`free_fall_time`: with no vibration the rod falls in at t = sqrt(2 (ell_0 - ell_inj) / g).
* :func:`eshelby_static`: the emergent configurational force. With a dead transverse tip load P and a
  frictionless fixed sleeve, H = B theta'^2/2 + P sin theta is conserved along the rod, so the axial
  force on the rod is exactly P sin theta_L (``force_exact``) for any guide shape; it equals M^2/(2B)
  (``force_sharp``, paper Eq. interfacial) only for a sharp exit. The rod is slid through the guide in small
  steps and the held axial force is measured from the guide's contact forces.
"""
from __future__ import annotations

import math
from typing import Optional

import mujoco
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from reduced.parameters import SystemParameters, get_preset
from .builder import GuideSettings, ModelSettings, build_model
from .simulation import Simulation

__all__ = ["elastica_cantilever", "cantilever_static", "euler_bernoulli_frequency", "cantilever_frequency",
           "free_fall_time", "eshelby_static", "STATIC_SETTLE_TOL"]

#: Largest generalized speed [rad/s or m/s] at which a damped static solve counts as settled: at
#: 1e-7 rad/s the creep left over a 0.1 s relaxation time is 1e-8 rad, far below the 1e-4 accuracy sought.
STATIC_SETTLE_TOL = 1e-7


def elastica_cantilever(ell: float, tip_force: float, bending_stiffness: float) -> dict:
    """Exact elastica of a cantilever of length ``ell`` clamped vertically, dead horizontal tip load P.

    Shooting on theta_L with B theta'' = -P cos(theta), theta(ell) = theta_L, theta'(ell) = 0,
    integrated to the clamp where theta(0) = 0 is required.

    Returns
    -------
    dict with theta_tip [rad], x_tip, y_tip [m] (from the clamp), moment at the clamp [N m].
    """
    P, B = tip_force, bending_stiffness

    def shoot(th_L, dense=False):
        def rhs(s, z):
            th, k, x, y = z
            return [k, -P * math.cos(th) / B, math.sin(th), math.cos(th)]
        sol = solve_ivp(rhs, [ell, 0.0], [th_L, 0.0, 0.0, 0.0], rtol=1e-12, atol=1e-14, method="DOP853")
        return sol.y[:, -1]

    th_L = brentq(lambda th: shoot(th)[0], 1e-12, 0.5 * math.pi - 1e-9, xtol=1e-15)
    th0, k0, x0, y0 = shoot(th_L)
    # integrated from the tip: x(0) - x(L) = x0, so the tip is at -x0, -y0 from the clamp
    return {"theta_tip": th_L, "x_tip": -x0, "y_tip": -y0, "moment": B * k0}


def _settle(sim: Simulation, max_time: float, tol: float = STATIC_SETTLE_TOL, chunk: int = 200) -> bool:
    """Step until every degree of freedom of the rod moves slower than ``tol`` (the sleeve's own creep
    between re-phasings of the oscillator drive, ~F dt / M ~ 4e-7 m/s, is not the rod's)."""
    n = int(max_time / sim.m.opt.timestep)
    rod = np.setdiff1d(np.arange(sim.m.nv), [sim.built.sleeve_dof])
    for _ in range(0, n, chunk):
        if not sim.step(chunk):
            raise RuntimeError(sim.failure)
        if np.abs(sim.d.qvel[rod]).max() < tol:
            return True
    return False


def cantilever_static(params: SystemParameters, ell: float, tip_force: float,
                      settings: ModelSettings = ModelSettings(n_segments=80),
                      damping: float = 0.05, max_time: float = 5.0) -> dict:
    """Static tip deflection of the MuJoCo chain clamped at the exit (gravity off, dead tip load P in +x).

    Parameters
    ----------
    ell : float
        External length [m] (rounded to whole segments of ds = L / N).
    tip_force : float
        P [N].
    damping : float
        Hinge damping fraction c [s] used only to reach the static state (it does not change it).

    Returns
    -------
    dict with theta_tip, x_tip, y_tip, ell (the rounded length) and settled (bool).
    """
    p = params.replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    built = build_model(p, settings.replace(hinge_damping=damping), ell=ell, clamped=True)
    sim = Simulation(built, damper=False, drive=False)
    sim.tip_force = np.array([tip_force, 0.0, 0.0])
    mujoco.mj_forward(sim.m, sim.d)
    ok = _settle(sim, max_time)
    mujoco.mj_forward(sim.m, sim.d)
    o = sim.observe()
    return {"theta_tip": o["theta_tip"], "x_tip": o["x_tip"], "y_tip": o["y_tip"], "ell": built.ell0,
            "settled": ok, "moment": o["moment"]}


def euler_bernoulli_frequency(ell: float, bending_stiffness: float, rod_density: float, tip_mass: float,
                              tip_rotary_inertia: float = 0.0) -> float:
    """First natural frequency [Hz] of a clamped Euler-Bernoulli beam with a tip mass M and rotary inertia J.

    W = A (cosh bx - cos bx) + C (sinh bx - sin bx) satisfies the clamp; the tip's moment and shear
    conditions B W'' = J omega^2 W' and B W''' = -M omega^2 W, with lam = b ell, mu = M / (gamma ell) and
    j = J / (gamma ell^3), make det [[ch + c - j lam^3 (sh + s), sh + s - j lam^3 (ch - c)],
    [sh - s + mu lam (ch - c), ch + c + mu lam (sh - s)]] vanish (ch = cosh lam, c = cos lam, sh, s the
    same of sinh, sin); for j = 0 that is 2 (1 + c ch + mu lam (c sh - s ch)) = 0. The first root lies in
    (0, 1.8751]; omega = lam^2 sqrt(B / (gamma ell^4)).
    """
    B, g = bending_stiffness, rod_density
    mu = tip_mass / (g * ell)
    j = tip_rotary_inertia / (g * ell ** 3)

    def det(lam):
        ch, c, sh, s = math.cosh(lam), math.cos(lam), math.sinh(lam), math.sin(lam)
        a11 = ch + c - j * lam ** 3 * (sh + s)
        a12 = sh + s - j * lam ** 3 * (ch - c)
        a21 = sh - s + mu * lam * (ch - c)
        a22 = ch + c + mu * lam * (sh - s)
        return a11 * a22 - a12 * a21

    grid = np.linspace(1e-4, 1.8751041, 400)
    vals = [det(x) for x in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] <= 0)
    lam = brentq(det, grid[k], grid[k + 1])
    return lam ** 2 * math.sqrt(B / (g * ell ** 4)) / (2 * math.pi)


def cantilever_frequency(params: SystemParameters, ell: float,
                         settings: ModelSettings = ModelSettings(n_segments=80),
                         n_periods: int = 6, amplitude: float = 1e-3) -> dict:
    """First natural frequency of the clamped chain with tip and distributed mass (gravity off).

    Two measures: ``eigen`` [Hz] from the generalized eigenproblem K v = omega^2 M v of the straight chain
    (M from ``mj_fullM``, K = diag(B / ds)); ``time`` [Hz] from the tip's zero crossings in a free
    vibration integrated by the model's own integrator, started at rest from a small static deflection;
    ``zeta_numerical``, the damping ratio the integrator adds (log decrement of the free vibration).
    """
    p = params.replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    built = build_model(p, settings, ell=ell, clamped=True)
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    dof = built.hinge_dof
    K = np.diag(m.jnt_stiffness[[int(m.dof_jntid[i]) for i in dof]])
    from scipy.linalg import eigh
    w2 = eigh(K, M[np.ix_(dof, dof)], eigvals_only=True)
    f_eig = math.sqrt(w2[0]) / (2 * math.pi)
    # time domain: release at rest from the static shape under a small tip load (mostly the first mode)
    sim = Simulation(built, damper=False, drive=False)
    loaded = Simulation(build_model(p, settings.replace(hinge_damping=0.05), ell=ell, clamped=True),
                        damper=False, drive=False)
    loaded.tip_force = np.array([1.0, 0.0, 0.0])
    _settle(loaded, 5.0)
    x_static = loaded.d.xpos[built.tip_body][0] - loaded.d.site_xpos[built.exit_site][0]
    sim.d.qpos[built.hinge_qpos] = loaded.d.qpos[built.hinge_qpos] * (amplitude / x_static)
    mujoco.mj_forward(sim.m, sim.d)
    h = m.opt.timestep
    n = int(n_periods / f_eig / h) + 2
    xs = np.empty(n)
    for i in range(n):
        sim.step(1)
        xs[i] = sim.d.xpos[built.tip_body][0] - sim.d.site_xpos[built.exit_site][0]
    t = h * np.arange(1, n + 1)
    s = np.sign(xs)
    idx = np.flatnonzero(s[1:] * s[:-1] < 0)
    tz = t[idx] - xs[idx] * h / (xs[idx + 1] - xs[idx])     # linear interpolation of the crossings
    f_time = 0.5 * (len(tz) - 1) / (tz[-1] - tz[0])
    # numerical damping of the integrator: logarithmic decrement of the positive peaks (no physical damping)
    # (amplitude of each half cycle between crossings: ln ratio per half period = pi zeta)
    pk = np.array([np.abs(xs[a + 1:b + 1]).max() for a, b in zip(idx[:-1], idx[1:])])
    zeta_num = float(-np.polyfit(np.arange(len(pk)), np.log(pk), 1)[0] / math.pi) if len(pk) >= 3 else float("nan")
    return {"eigen": f_eig, "time": f_time, "ell": built.ell0, "n_crossings": len(tz), "zeta_numerical": zeta_num}


def free_fall_time(params: SystemParameters, ell0: float = 0.43, injection_length: Optional[float] = None,
                   settings: ModelSettings = ModelSettings(n_segments=80)) -> dict:
    """Fall time of the straight rod released at rest from ``ell0`` with the sleeve still (no damper).

    Returns
    -------
    dict with ``mujoco`` and ``exact`` = sqrt(2 (ell0 - ell_inj) / g) [s], and ``ell_inj`` [m].
    """
    p = params.replace(u_amp=0.0, zeta=0.0)
    built = build_model(p, settings, ell=ell0)
    sim = Simulation(built, damper=False, drive=False)
    mujoco.mj_forward(sim.m, sim.d)
    inj = injection_length if injection_length is not None else max(0.01, 2 * built.ds)
    h = sim.m.opt.timestep
    ell_prev, t_prev = sim.ell, 0.0
    for i in range(int(2.0 / h)):
        if not sim.step(1):
            raise RuntimeError(sim.failure)
        ell = sim.ell
        if ell < inj:
            t = t_prev + h * (ell_prev - inj) / (ell_prev - ell)
            return {"mujoco": t, "exact": math.sqrt(2 * (ell0 - inj) / p.gravity), "ell_inj": inj}
        ell_prev, t_prev = ell, sim.d.time
    raise RuntimeError("the rod did not fall in within 2 s")


def eshelby_static(ell: float = 0.4, tip_force: float = 5.0, params: Optional[SystemParameters] = None,
                   settings: Optional[ModelSettings] = None, *, step: float = 5e-4, n_cells: int = 2,
                   damping: float = 0.05, settle_time: float = 2.0, settle_tol: float = 1e-6) -> dict:
    """Static emergent configurational force at the sleeve exit.

    Gravity off, sleeve fixed, a dead transverse load P (+x) on the tip. The rod's axial position is held by
    the equality ``rod_hold`` and moved in steps of ``step`` over ``n_cells`` segment lengths around
    external length ``ell``; at each position the held axial force is the sum of the guide's contact
    forces on the rod along the sleeve axis (nothing in the model knows about configurational forces).

    Parameters
    ----------
    ell : float
        Nominal external length [m].
    tip_force : float
        P [N], > 0.
    params : SystemParameters, optional
        Default: exp130 with the rod shortened to ell + 0.15 m (same gamma, B, cross-section).
    settings : ModelSettings, optional
        Default: ModelSettings() (ds = 10 mm if L = 0.8).
    step : float
        Axial step [m]; the positions cover whole cells.
    damping : float
        Hinge damping fraction c [s] to reach each static state (does not change it).

    Returns
    -------
    dict
        force_exact (mean of P sin theta_L over the positions) [N], force_sharp (mean M^2/(2B), M the
        measured moment at the nominal exit) [N], force_mean (cell-averaged contact force) [N],
        mean_rel_error (force_mean / force_exact - 1), detent_peak_to_peak_rel ((max - min) / force_mean),
        theta_tip (mean) [rad], n_positions, and per-position arrays ``positions``.
    """
    if not (tip_force > 0 and math.isfinite(tip_force)):
        raise ValueError(f"tip_force = {tip_force!r} must be a positive force in N")
    if not (0.05 <= ell <= 2.0):
        raise ValueError(f"ell = {ell!r} is outside the allowed range [0.05, 2] m")
    if not (0.0 < step <= 0.01):
        raise ValueError(f"step = {step!r} is outside the allowed range (0, 0.01] m")
    if params is None:
        base = get_preset("exp130")
        L = ell + 0.15
        params = base.replace(rod_length=L, rod_mass=base.rod_density * L)
    p = params.replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    if settings is None:
        ds_target = 0.01
        settings = ModelSettings(n_segments=max(4, int(round(p.rod_length / ds_target))))
    ds = p.rod_length / settings.n_segments
    # the rigid root must stay below the exit over the whole slide (ell + n_cells ds / 2)
    n_root = max(1, int((p.rod_length - ell - (0.5 * n_cells + 2) * ds) / ds))
    settings = settings.replace(hinge_damping=damping, rigid_root_segments=min(settings.rigid_root_segments, n_root))
    built = build_model(p, settings, ell=ell)
    sim = Simulation(built, damper=False, drive=False)
    sim.tip_force = np.array([tip_force, 0.0, 0.0])
    eq = built.hold_equality
    sim.d.eq_active[eq] = 1
    n_pos = int(round(n_cells * ds / step))
    offsets = (np.arange(n_pos) - n_pos // 2) * (n_cells * ds / n_pos)
    rows = []
    potential = []
    unsettled = 0
    mujoco.mj_forward(sim.m, sim.d)
    # one extra position closes the last cell, so the potential difference spans whole cells exactly
    for k, dq in enumerate(np.append(offsets, offsets[0] + n_cells * ds)):
        sim.m.eq_data[eq, 0] = dq
        unsettled += not _settle(sim, settle_time if k == 0 else 0.5 * settle_time, settle_tol)
        mujoco.mj_forward(sim.m, sim.d)
        potential.append((sim.ell, _static_potential(sim, tip_force)))
        if k == n_pos:
            break
        o = sim.observe()
        rows.append((sim.ell, o["axial_contact_force"], tip_force * math.sin(o["theta_tip"]), o["eshelby_from_moment"],
                     o["theta_tip"], o["max_penetration"], _axial_contacts(sim, 0.01 * tip_force * math.sin(o["theta_tip"]))))
    a = np.array(rows)
    force = a[:, 1]
    mean = float(force.mean())
    exact = float(a[:, 2].mean())
    pot = np.array(potential)
    # -dPi/d(ell) over whole cells: the energy the guide releases per unit length, snap-throughs included
    force_energy = float(-(pot[-1, 1] - pot[0, 1]) / (pot[-1, 0] - pot[0, 0]))
    return {
        "force_exact": exact, "force_sharp": float(a[:, 3].mean()), "force_mean": mean,
        "mean_rel_error": mean / exact - 1.0,
        "detent_peak_to_peak_rel": float((force.max() - force.min()) / mean) if mean != 0 else float("inf"),
        "force_energy": force_energy, "energy_rel_error": force_energy / exact - 1.0,
        "theta_tip": float(a[:, 4].mean()), "n_positions": int(n_pos), "ds": ds, "ell": ell,
        "tip_force": tip_force, "max_penetration": float(a[:, 5].max()),
        "n_unsettled": int(unsettled),   # positions whose residual speed stayed above settle_tol
        # how many guide contacts push the rod axially (> 1 % of P sin theta_L each), fewest and most
        "axial_contacts_min": int(a[:, 6].min()), "axial_contacts_max": int(a[:, 6].max()),
        "positions": {"ell": a[:, 0].tolist(), "force": force.tolist(), "force_exact": a[:, 2].tolist(),
                      "force_sharp": a[:, 3].tolist(), "potential": pot[:-1, 1].tolist()},
    }


def _axial_contacts(sim: Simulation, threshold: float) -> int:
    """Number of guide contacts whose force on the rod has an axial component above ``threshold`` [N]."""
    m, d = sim.m, sim.d
    f6 = np.zeros(6)
    n = 0
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, f6)
        if abs(f6[0] * d.contact[i].frame[2]) > threshold:
            n += 1
    return n


def _static_potential(sim: Simulation, tip_force: float) -> float:
    """Total potential Pi of the static rod [J]: hinge springs + guide contacts (each a spring of constant
    impedance, energy f * penetration / 2) - P x_tip. The held axial force is -dPi/d(ell) wherever the
    equilibrium branch is continuous; a jump of Pi between neighbouring positions is a snap-through."""
    m, d, b = sim.m, sim.d, sim.built
    hinge = 0.5 * float(np.sum(m.jnt_stiffness[m.dof_jntid[b.hinge_dof]] * d.qpos[b.hinge_qpos] ** 2))
    contact = 0.0
    for i in range(d.ncon):
        c = d.contact[i]
        if c.efc_address >= 0 and c.dist < 0.0:
            contact += 0.5 * float(d.efc_force[c.efc_address]) * (-float(c.dist))
    return hinge + contact - tip_force * float(d.site_xpos[m.site("tip").id][0])


def eshelby_static_for_rod(ell: float = 0.4, tip_force: float = 5.0, *, n_segments: Optional[int] = None,
                   params: Optional[SystemParameters] = None, **kwargs) -> dict:
    """Static emergent configurational force (:func:`eshelby_static`) for a full-length rod's ds, for the CLI.

    Parameters
    ----------
    ell : float
        Nominal external length [m].
    tip_force : float
        Dead transverse tip load P [N].
    n_segments : int, optional
        N of the full-length rod of ``params`` (default exp130, L = 0.8 m): ds = L / N (default 80,
        ds = 10 mm). The static model keeps ds and shortens the rod to ell + 0.15 m.
    **kwargs
        ``guide`` (GuideSettings) or passed on (``step``, ``n_cells``, ``settings``, ``damping``).

    Returns
    -------
    dict with force_exact, force_sharp, force_mean, mean_rel_error, detent_peak_to_peak_rel, theta_tip,
    n_positions (and ds, per-position arrays).
    """
    from reduced.parameters import get_preset
    base = params if params is not None else get_preset("exp130")
    n = 80 if n_segments is None else int(n_segments)
    if not (4 <= n <= 640):
        raise ValueError(f"n_segments = {n_segments!r} is outside the allowed range [4, 640]")
    ds = base.rod_length / n
    L = ell + 0.15
    short = base.replace(rod_length=L, rod_mass=base.rod_density * L)
    guide = kwargs.pop("guide", None) or GuideSettings()
    settings = kwargs.pop("settings", None) or ModelSettings(n_segments=max(4, int(round(L / ds))), guide=guide)
    return eshelby_static(ell, tip_force, short, settings, **kwargs)
