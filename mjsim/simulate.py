"""Run the MuJoCo rod through the oscillating sleeve and record the paper's observables.

The sleeve follows u_g(t) = u_amp cos(omega t + phase) (paper, Eq. of X = x + u_g) through the
position actuator ``sleeve_drive`` (PD with velocity feed-forward in ``sleeve_drive_velocity`` and an
inertial feed-forward M u_g'' applied to the slide). The tip damper of the reduced model,
c(ell) = 2 zeta sqrt(3 m B / ell^3) (paper, after Eq. boundcond), acts on the tip mass's absolute
velocity as an applied force (``xfrc_applied``); ell is the measured external length, m = params.mass.
Nothing here knows about configurational forces: the force at the exit emerges from the guide's
contact forces, recorded as ``axial_contact_force`` (summed along the sleeve axis from
``mj_contactForce``); ``eshelby_from_moment`` is M^2/(2B) from the chain's own exit moment, the quantity
the reduced model calls its configurational force. ``exit_contact_height`` is the height above the flare
vertex of the highest guide contact that carries load: the effective exit.

Starts: (a) ``'reduced'`` a reduced-model tip state (shape and velocities from the exact elastica,
by default the settled reduced orbit at a whole period), (b) ``'hold'`` hold-and-release, (c) a saved
state file (:func:`save_state`). ``'auto'`` = (a) where the reduced model is sustained, else (b).
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, asdict
from pathlib import Path
from typing import Optional, Union

import mujoco
import numpy as np

from reduced import elastica
from reduced.dynamics import INJECTION_LENGTH
from reduced.engine import EngineState, OrbitStart, default_ell_hold, injection_length, orbit_tip_state
from reduced.io import write_json
from reduced.parameters import SystemParameters
from reduced.results import SimulationResult
from .builder import BuiltModel, ModelSettings, GuideSettings, build_model

__all__ = ["Simulation", "RunSettings", "run_mujoco", "reduced_orbit_state", "save_state", "load_state",
           "eshelby_static", "INJECTION_LENGTH", "PENETRATION_LIMIT"]

#: Injection: ell below :func:`reduced.engine.injection_length` (1 cm, and at least 2 ds for the chain).
#: Largest admissible penetration of a node into the guide, as a fraction of the strip thickness H:
#: beyond a quarter of H the contact no longer represents a rigid frictionless sleeve.
PENETRATION_LIMIT = 0.25
#: A node below the exit further than this fraction of H outside the guide line has tunnelled.
TUNNEL_LIMIT = 1.0
#: Collision window around the exit [m]: nodes deeper than WINDOW_BELOW (at least 4 ds) inside the
#: sleeve, or higher than WINDOW_ABOVE (at least 2 ds) above the flare top, are not collision-tested.
#: The exit couple is carried within a few ds of the exit; deeper inside the straight chain is held by
#: the prismatic root and its own stiffness (lateral inertial load gamma * omega^2 u_amp ~ 0.1 N/m for
#: exp130 at 2.5 Hz bends the 0.16 m inner span by < 1 um). It halves the active contacts; the tunnelling
#: guard still checks every node below the exit at every sample. Off by default (``Simulation(...,
#: collision_window=True)`` to try it): measured 1.12-1.35x at N = 80 on a loaded machine, light rod
#: 10 s ell_mean 0.44146 vs 0.43979 m without it; not yet validated over 40 s, so not the default.
WINDOW_BELOW = 0.04
WINDOW_ABOVE = 0.02
#: Steps between moves of the window (a node moves ~ell' h WINDOW_EVERY < 1 mm in that time).
WINDOW_EVERY = 10

#: Normal force [N] above which a guide contact counts as carrying the rod (for the effective exit): the
#: light rod's exit contacts carry ~0.1-10 N; 1e-4 N is below any load that shapes the rod.
CONTACT_FORCE_FLOOR = 1e-4

#: Samples per period when none are given (multiple of 4: includes t = k/f, (k + 1/4)/f, (k + 1/2)/f).
SAMPLES_PER_PERIOD = 100


@dataclass(frozen=True)
class RunSettings:
    """How a run is sampled and stopped.

    Parameters
    ----------
    samples_per_period : int
        Observables per drive period (the step is adjusted so that a period is a whole number of steps).
    injection_length : float or None
        ell [m] below which the run ends as injected; None = max(INJECTION_LENGTH, 2 ds).
    penetration_limit : float
        Largest node penetration into the guide [fraction of H] before the run ends as diverged.
    """

    samples_per_period: int = SAMPLES_PER_PERIOD
    injection_length: Optional[float] = None
    penetration_limit: float = PENETRATION_LIMIT

    def __post_init__(self) -> None:
        if not (isinstance(self.samples_per_period, (int, np.integer)) and 1 <= self.samples_per_period <= 10000):
            raise ValueError(f"samples_per_period = {self.samples_per_period!r} is outside [1, 10000]")
        if not (0.0 < self.penetration_limit <= 1.0):
            raise ValueError(f"penetration_limit = {self.penetration_limit!r} is outside (0, 1] (fraction of H)")


class Simulation:
    """A built model, its data and the drive; steps with the tip damper and every-step guards.

    Parameters
    ----------
    built : BuiltModel
    phase : float
        Drive phase at t = 0 [rad]: u_g = u_amp cos(omega t + phase).
    damper : bool
        Apply the reduced model's tip damper c(ell) v (default True).
    drive : bool
        Drive the sleeve (False: the sleeve is held at u = 0 by the same PD loop).
    collision_window : bool
        Collision-test only the nodes near the exit (:data:`WINDOW_BELOW`); an experimental speed-up.
    """

    def __init__(self, built: BuiltModel, phase: float = 0.0, *, damper: bool = True, drive: bool = True,
                 collision_window: bool = False):
        self.built = built
        self.m = built.model
        self.d = mujoco.MjData(self.m)
        self.p = built.params
        self.phase = float(phase)
        self.damper = damper
        self.drive = drive
        self.u_amp = self.p.u_amp if drive else 0.0
        self.omega = self.p.omega
        st = built.settings
        self.drive_mass = st.sleeve_mass + self.p.tip_mass + self.p.rod_mass
        self.c_coef = 2.0 * self.p.zeta * math.sqrt(3.0 * self.p.bending_stiffness)
        self._v6 = np.zeros(6)
        self._f6 = np.zeros(6)
        self.failure: Optional[str] = None
        self.max_penetration = 0.0
        self.tip_force = np.zeros(3)   # extra dead load on the tip (static tests) [N]
        self._guide = set(int(g) for g in built.guide_geoms)
        self._nodes = set(int(g) for g in built.node_geoms)
        self._node_arr = built.node_geoms
        self._xw = 0.5 * self.p.rod_thickness + st.guide.clearance
        # Collision window: only nodes between WINDOW_BELOW below the exit and the flare top (+ margin)
        # are tested against the guide; it is moved every WINDOW_EVERY steps.
        self._window = None
        if collision_window and not built.clamped:
            ds = built.ds
            self._window = (-max(WINDOW_BELOW, 4.0 * ds), st.guide.flare_height + max(WINDOW_ABOVE, 2.0 * ds))
            self._contype0 = self.m.geom_contype[self._node_arr].copy()
        self._steps = 0
        # views and constants of the per-step loop (MjData's arrays are fixed buffers)
        self._ctrl = self.d.ctrl
        self._qfrc = self.d.qfrc_applied
        self._tip_xfrc = self.d.xfrc_applied[built.tip_body]
        self._warning_number = self.d.warning.number
        self._m_lat0, self._m_lat1 = self.p.lateral_mass_coefficients

    # ---- kinematics --------------------------------------------------------------------------
    def u_g(self, t: float) -> tuple[float, float, float]:
        """u_g, du_g/dt, d2u_g/dt2 at time t [m, m/s, m/s^2]."""
        a, w = self.u_amp, self.omega
        ph = w * t + self.phase
        return a * math.cos(ph), -a * w * math.sin(ph), -a * w * w * math.cos(ph)

    @property
    def ell(self) -> float:
        """External length ell = ell0 + q(rod_slide) [m] (the straight inner rod is inextensible)."""
        b = self.built
        return b.ell0 if b.slide_qpos is None else b.ell0 + float(self.d.qpos[b.slide_qpos])

    def _apply_controls(self) -> None:
        d = self.d
        u, v, a = self.u_g(d.time)
        ctrl = self._ctrl
        ctrl[0] = u
        ctrl[1] = v
        self._qfrc[self.built.sleeve_dof] = self.drive_mass * a
        f = self._tip_xfrc
        f[:3] = self.tip_force
        if self.damper and self.c_coef > 0.0:
            ell = max(self.ell, 1e-3)
            # c = 2 zeta sqrt(3 m B / ell^3) with the reduced model's lateral mass (m, or the rayleigh m_lat(ell))
            c = self.c_coef * math.sqrt(self._m_lat0 + self._m_lat1 * ell) / ell ** 1.5
            v6 = self._v6
            mujoco.mj_objectVelocity(self.m, d, mujoco.mjtObj.mjOBJ_BODY, self.built.tip_body, v6, 0)
            f[0] += -c * v6[3]
            f[1] += -c * v6[4]
            f[2] += -c * v6[5]

    def step(self, n: int = 1) -> bool:
        """Advance ``n`` steps; returns False (and sets ``failure``) when a guard trips."""
        m, d = self.m, self.d
        pen_lim = self._pen_limit
        warn = self._warning_number
        step = mujoco.mj_step
        for _ in range(n):
            if self._window is not None and self._steps % WINDOW_EVERY == 0:
                self._move_window()
            self._steps += 1
            self._apply_controls()
            t_before = d.time          # MuJoCo may auto-reset the data (and its clock) on a bad state
            step(m, d)
            if warn.any():
                w = [mujoco.mjtWarning(i).name for i in np.flatnonzero(warn)]
                self.failure = f"diverged: MuJoCo warning {', '.join(w)} in the step from t = {t_before:.6f} s"
                return False
            if d.ncon:
                pen = -float(d.contact.dist.min())
                if pen > self.max_penetration:
                    self.max_penetration = pen
                    if pen > pen_lim:
                        self.failure = (f"diverged: penetration {pen * 1e3:.3f} mm exceeds "
                                        f"{pen_lim * 1e3:.3f} mm at t = {d.time:.6f} s")
                        return False
        if not np.isfinite(d.qpos).all() or not np.isfinite(d.qvel).all():
            self.failure = f"diverged: non-finite state at t = {d.time:.6f} s"
            return False
        return True

    _pen_limit = PENETRATION_LIMIT * 2.04e-3

    def rod_energy(self) -> float:
        """Mechanical energy of rod and tip mass [J]: absolute kinetic energy, gravity (world z), hinge
        springs; MuJoCo's total (mj_energyPos + mj_energyVel, evaluated here rather than at every step) less
        the driven sleeve's kinetic and gravity terms. Call after :func:`mujoco.mj_forward`."""
        m, d, b = self.m, self.d, self.built
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        sb = m.dof_bodyid[b.sleeve_dof]
        ms = m.body_mass[sb]
        sleeve = 0.5 * ms * d.qvel[b.sleeve_dof] ** 2 - ms * float(np.dot(m.opt.gravity, d.xipos[sb]))
        return float(d.energy[0] + d.energy[1] - sleeve)

    def _move_window(self) -> None:
        """Switch guide collisions on only for nodes inside the collision window around the exit."""
        d = self.d
        z = d.geom_xpos[self._node_arr, 2] - d.site_xpos[self.built.exit_site][2]
        lo, hi = self._window
        self.m.geom_contype[self._node_arr] = np.where((z > lo) & (z < hi), self._contype0, 0)

    # ---- observables -------------------------------------------------------------------------
    def observe_tip(self) -> dict:
        """Tip position relative to the exit [m] and velocity relative to the sleeve [m/s] (after
        :func:`mujoco.mj_forward`)."""
        d, b = self.d, self.built
        ex = d.site_xpos[b.exit_site]
        tip = d.xpos[b.tip_body]
        mujoco.mj_objectVelocity(self.m, d, mujoco.mjtObj.mjOBJ_BODY, b.tip_body, self._v6, 0)
        vsl = float(d.qvel[b.sleeve_dof])
        return {"x_tip": float(tip[0] - ex[0]), "y_tip": float(tip[2] - ex[2]),
                "vx_tip": float(self._v6[3] - vsl), "vy_tip": float(self._v6[5])}

    def observe(self) -> dict:
        """Observables of the current state (call after :func:`mujoco.mj_forward`)."""
        m, d, b, p = self.m, self.d, self.built, self.p
        ex = d.site_xpos[b.exit_site]
        tip = d.xpos[b.tip_body]
        R = d.xmat[b.tip_segment_body]
        theta = math.atan2(R[2], R[8])     # tip tangent (z axis of the last segment) from vertical
        ell = self.ell
        # exit moment: hinge moments (B/ds) q_k extrapolated linearly to the exit from the first two nodes
        # whose cell [s_k - ds/2, s_k + ds/2] lies wholly outside (a hinge straddling the exit carries only
        # the curvature of the part of its cell that is outside)
        sig = b.hinge_s - (p.rod_length - ell)
        q = d.qpos[b.hinge_qpos]
        k_out = np.flatnonzero(sig >= (0.0 if b.clamped else 0.5 * b.ds))
        if len(k_out) >= 2:
            i1, i2 = k_out[0], k_out[1]
            M1, M2 = q[i1], q[i2]
            kap = M1 - sig[i1] * (M2 - M1) / (sig[i2] - sig[i1])
            moment = p.bending_stiffness * kap / b.ds
        else:
            moment = 0.0
        axial = 0.0
        lateral = 0.0
        top = -math.inf
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in self._guide and g2 in self._nodes:
                sgn = 1.0
            elif g2 in self._guide and g1 in self._nodes:
                sgn = -1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, self._f6)
            n = c.frame[:3]
            axial += sgn * self._f6[0] * n[2]
            lateral += sgn * self._f6[0] * n[0]
            if self._f6[0] > CONTACT_FORCE_FLOOR:
                top = max(top, float(c.pos[2]))
        u = float(d.qpos[b.sleeve_qpos])
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b.tip_body, self._v6, 0)
        vsl = float(d.qvel[b.sleeve_dof])
        return {
            "t": d.time, "ell": ell, "theta_tip": theta, "x_tip": tip[0] - ex[0], "y_tip": tip[2] - ex[2],
            "u_sleeve": u, "tracking_error": u - self.u_g(d.time)[0],
            "vx_tip": self._v6[3] - vsl, "vy_tip": self._v6[5],
            "moment": moment, "axial_contact_force": axial, "lateral_contact_force": lateral,
            "exit_contact_height": top - ex[2] if top > -math.inf else math.nan,
            "eshelby_from_moment": moment ** 2 / (2 * p.bending_stiffness),
            "max_penetration": self.max_penetration, "energy": self.rod_energy(),
        }

    def tunnelled(self) -> Optional[str]:
        """Reason string if a node below the exit lies outside the guide line (tunnelled), else None."""
        d, b = self.d, self.built
        if b.clamped:
            return None
        ex = d.site_xpos[b.exit_site]
        rel = d.geom_xpos[self._node_arr] - ex
        below = rel[:, 2] < -0.01
        off = np.abs(rel[below, 0])
        lim = self._xw + TUNNEL_LIMIT * self.p.rod_thickness
        if off.size and off.max() > lim:
            return f"diverged: a node tunnelled through the guide ({off.max() * 1e3:.2f} mm off axis) at t = {d.time:.5f} s"
        return None

    # ---- state -------------------------------------------------------------------------------
    def set_reduced_state(self, x_tip: float, y_tip: float, vx_tip: float = 0.0, vy_tip: float = 0.0,
                          h: float = 1e-6, t_start: float = 0.0) -> None:
        """Put the chain on the exact elastica through the tip (x_tip, y_tip) relative to the exit, moving
        with the tip velocity (vx_tip, vy_tip) relative to the sleeve (massless-rod kinematics), at time
        ``t_start`` with the sleeve on u_g(t_start). Nodes lie on the elastica; segment angles are its chords."""
        b, d = self.built, self.d
        q0, ell0 = self._chain_angles(x_tip, y_tip)
        mujoco.mj_resetData(self.m, d)
        d.time = t_start
        speed = math.hypot(vx_tip, vy_tip)
        if speed > 0:
            dt = h / speed
            qp, lp = self._chain_angles(x_tip + vx_tip * dt, y_tip + vy_tip * dt, ell_nominal=None)
            qm, lm = self._chain_angles(x_tip - vx_tip * dt, y_tip - vy_tip * dt, ell_nominal=None)
            qd, ld = (qp - qm) / (2 * dt), (lp - lm) / (2 * dt)
        else:
            qd, ld = np.zeros_like(q0), 0.0
        d.qpos[b.hinge_qpos] = q0
        d.qvel[b.hinge_dof] = qd
        d.qpos[b.slide_qpos] = ell0 - b.ell0
        d.qvel[b.slide_dof] = ld
        u, v, _ = self.u_g(t_start)
        d.qpos[b.sleeve_qpos] = u
        d.qvel[b.sleeve_dof] = v
        mujoco.mj_forward(self.m, d)

    def _chain_angles(self, x_tip, y_tip, ell_nominal=None):
        b, p = self.built, self.p
        st = elastica.tip_state(x_tip, y_tip, p.bending_stiffness)
        ell = st.ell
        sig = b.node_s - (p.rod_length - ell)   # arc length of each node from the exit
        out = sig > 0
        xs = np.zeros(len(sig))
        ys = sig.copy()
        if out.any():
            sh = elastica.rod_shape(x_tip, y_tip, p.bending_stiffness, s=np.clip(sig[out], 0.0, ell))
            xs[out], ys[out] = sh["x"], sh["y"]
        phi = np.arctan2(np.diff(xs), np.diff(ys))             # chord angle of each segment
        return np.diff(phi), ell

    def get_state(self) -> np.ndarray:
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        s = np.empty(mujoco.mj_stateSize(self.m, spec))
        mujoco.mj_getState(self.m, self.d, s, spec)
        return s

    def set_state(self, s: np.ndarray) -> None:
        mujoco.mj_setState(self.m, self.d, np.asarray(s, dtype=float), mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.m, self.d)


def _payload(sim: Simulation) -> dict:
    """What is needed to rebuild ``sim``'s model and put it back in its state (in memory)."""
    return {"state": sim.get_state(), "params": sim.p, "settings": sim.built.settings, "ell0": sim.built.ell0,
            "phase": sim.phase, "time": sim.d.time}


def engine_state(sim: Simulation, origin: Optional[dict] = None) -> EngineState:
    """The engine-neutral :class:`~reduced.engine.EngineState` of ``sim`` (call after ``mj_forward``)."""
    o = sim.observe_tip()
    t = float(sim.d.time)
    return EngineState("mujoco", t, float((sim.omega * t + sim.phase) % (2 * math.pi)), o["x_tip"], o["y_tip"],
                       o["vx_tip"], o["vy_tip"], sim.p, payload=_payload(sim), origin=dict(origin or {}))


def save_state(sim_or_state, path) -> Path:
    """Save the full integration state of a :class:`Simulation` (or a MuJoCo
    :class:`~reduced.engine.EngineState`) with what is needed to rebuild its model (.npz + .json)."""
    pl = sim_or_state.payload if isinstance(sim_or_state, EngineState) else _payload(sim_or_state)
    path = Path(path).with_suffix(".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    np.savez(tmp, state=pl["state"])
    os.replace(tmp, path)
    meta = {"params": pl["params"].to_dict(), "settings": _settings_dict(pl["settings"]), "ell0": pl["ell0"],
            "phase": pl["phase"], "time": pl["time"]}
    if isinstance(sim_or_state, EngineState):
        meta["origin"] = sim_or_state.origin
    write_json(path.with_suffix(".json"), meta)
    return path


def load_state(path) -> dict:
    """Read a file written by :func:`save_state`: dict with ``state``, ``params``, ``settings``, ``ell0``,
    ``phase``, ``time`` (and ``file``). Raises ValueError naming the file when it is missing, unreadable
    or not such a state."""
    path = Path(path).with_suffix(".npz")
    try:
        meta = json.loads(path.with_suffix(".json").read_text())
        with np.load(path) as z:
            meta["state"] = np.asarray(z["state"], dtype=float)
        meta["params"] = SystemParameters.from_dict(meta["params"])
        g = meta["settings"].pop("guide")
        g = GuideSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in g.items()})
        meta["settings"] = ModelSettings(**meta["settings"], guide=g)
        meta["ell0"] = float(meta["ell0"])
        meta["phase"] = float(meta["phase"])
        meta["time"] = float(meta["time"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError, EOFError) as e:
        raise ValueError(f"start = {str(path)!r} is not a readable saved state (.npz + .json written by "
                         f"save_state): {type(e).__name__}: {e}") from None
    meta["file"] = str(path)
    return meta


def load_engine_state(path) -> EngineState:
    """A saved state file as an :class:`~reduced.engine.EngineState` (rebuilds the model once to read
    the tip)."""
    saved = load_state(path)
    built = build_model(saved["params"], saved["settings"], ell=saved["ell0"])
    sim = Simulation(built, 0.0)
    try:
        sim.set_state(saved["state"])
    except Exception as e:   # a state vector of the wrong size
        raise ValueError(f"start = {str(path)!r}: the saved state does not fit its own model ({e})") from None
    sim.phase = saved["phase"]
    st = engine_state(sim, origin={"start": "saved", "file": str(path)})
    return dataclasses.replace(st, payload={**st.payload, "time": saved["time"], "file": str(path)})


def _settings_dict(st: ModelSettings) -> dict:
    return asdict(st)


def reduced_orbit_state(params: SystemParameters, settle_periods: int = 2000, phase_fraction: float = 0.25):
    """The reduced model's state after ``settle_periods + phase_fraction`` periods from the counter-phase
    start (paper lumping m = m_L + gamma L), with its run.

    The default quarter period puts the start where the rod is nearly straight and fastest: at a whole
    period (u_g = +u_amp) the orbit is at its largest deflection, where the elastica's curvature near the
    exit (up to ~2.1 1/m for System B) exceeds the flare's 1/R and the chain would start inside the guide.

    Returns
    -------
    (TipInitialState or None, SimulationResult): None if the reduced model is not sustained. The state's
    ``phase`` is the drive phase omega t mod 2 pi at which it holds.
    """
    return orbit_tip_state(params, OrbitStart(settle_periods=settle_periods, phase_fraction=phase_fraction))


def _versions() -> dict:
    from reduced.dynamics import _versions as reduced_versions
    return {**reduced_versions(), "mujoco": mujoco.__version__}


#: Free rod length kept between a start's external length and the rigid root's cap [m].
ROOT_MARGIN = 0.05


#: when ell comes this close to the rigid root's top (the cap L - n_root ds), the root is shortened [m]
ROOT_RELEASE_AHEAD = 0.04


def shorten_root(sim: Simulation, ell_cap: float) -> Simulation:
    """The same state on a model whose rigid root ends at least ``ell_cap`` below the top of the rod.

    The root is rigid and straight, so the hinges it gives back start at zero angle and zero rate: the
    configuration and the velocities carry over exactly (the solver's warm start too, for the degrees of
    freedom both models have). Returns a
    new :class:`Simulation` (the old one is left as it was)."""
    b = sim.built
    p, st = b.params, b.settings
    n_new = max(1, int(math.floor((p.rod_length - ell_cap) / b.ds + 1e-9)))
    if n_new >= st.rigid_root_segments:
        return sim
    nb = build_model(p, st.replace(rigid_root_segments=n_new), ell=b.ell0, hold=b.hold_equality is not None)
    new = Simulation(nb, sim.phase, damper=sim.damper, drive=sim.drive, collision_window=sim._window is not None)
    m0, d0, m1, d1 = sim.m, sim.d, new.m, new.d
    d1.time = d0.time
    for j in range(m1.njnt):
        j0 = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_JOINT, m1.joint(j).name)
        if j0 >= 0:
            d1.qpos[m1.jnt_qposadr[j]] = d0.qpos[m0.jnt_qposadr[j0]]
            d1.qvel[m1.jnt_dofadr[j]] = d0.qvel[m0.jnt_dofadr[j0]]
            d1.qacc_warmstart[m1.jnt_dofadr[j]] = d0.qacc_warmstart[m0.jnt_dofadr[j0]]
    d1.act[:] = d0.act
    d1.ctrl[:] = d0.ctrl
    d1.eq_active[:] = d0.eq_active
    new.tip_force = sim.tip_force.copy()
    new.max_penetration = sim.max_penetration
    new._pen_limit = sim._pen_limit
    new._steps = sim._steps
    mujoco.mj_forward(m1, d1)
    return new


def _root_for(settings: ModelSettings, params: SystemParameters, ell_start: float) -> ModelSettings:
    """Size the rigid root for a run that starts at external length ``ell_start``.

    With ``settings.root_inner_length`` set (default), the root's top sits that far below the exit: only
    the rod that can touch the guide stays a chain of hinges (the straight inner rod between zero-clearance
    walls carries no bending), which is what makes the model fast (benchmarks/bench_mujoco.txt). The run
    then stops as ``diverged`` if ell grows past ell_start + root_inner_length. Otherwise the root is only
    shortened, if needed, so that its cap L - n_root ds lies ROOT_MARGIN above ell_start.
    """
    ds = params.rod_length / settings.n_segments
    n_max = int(math.floor((params.rod_length - ell_start - ROOT_MARGIN) / ds + 1e-9))
    if n_max < 1:
        raise ValueError(f"ell = {ell_start:.4g} m at the start leaves less than {ROOT_MARGIN} m of rod inside "
                         f"the sleeve (L = {params.rod_length} m)")
    if settings.root_inner_length is not None:
        n_root = int(math.floor((params.rod_length - ell_start - settings.root_inner_length) / ds + 1e-9))
        return settings.replace(rigid_root_segments=max(1, min(n_root, n_max, settings.n_segments - 3)))
    if settings.rigid_root_segments > n_max:
        settings = settings.replace(rigid_root_segments=n_max)
    return settings


def _trimmed_step(params: SystemParameters, timestep: float, samples_per_period: int) -> tuple[int, float]:
    """(steps per sample, h): the largest step <= ``timestep`` that makes a drive period a whole number of
    samples and steps."""
    k = max(1, int(math.ceil(params.period / samples_per_period / timestep - 1e-9)))
    return k, params.period / (samples_per_period * k)


def start_ell(params: SystemParameters, settle_periods: int = 2000) -> tuple[float, str]:
    """External length at which ``run_mujoco(start='auto')`` builds its model, and the start it uses."""
    initial, _ = reduced_orbit_state(params, settle_periods)
    if initial is not None:
        return float(elastica.tip_state(initial.x, initial.y, params.bending_stiffness).ell), "reduced"
    return default_ell_hold(params), "hold"


def run_settings(params: SystemParameters, settings: ModelSettings, ell_start: float,
                 samples_per_period: int = SAMPLES_PER_PERIOD) -> ModelSettings:
    """The settings a run starting at ``ell_start`` compiles: trimmed step, rigid root sized for the start."""
    _, h = _trimmed_step(params, settings.timestep, samples_per_period)
    return _root_for(settings.replace(timestep=h), params, ell_start)


def run_mujoco(params: SystemParameters, duration: float, start: Union[str, Path] = "auto", *,
               n_segments: int = 80, timestep: float = 1e-4, samples_per_period: int = SAMPLES_PER_PERIOD,
               settings: Optional[ModelSettings] = None, run: RunSettings = RunSettings(),
               initial=None, ell_hold: Optional[float] = None, hold_time: float = 4.0,
               settle_periods: int = 2000, state_out: Optional[Path] = None,
               model_out: Optional[Path] = None, progress: bool = False,
               sample_callback=None, saved: Optional[dict] = None,
               whole_periods: bool = False) -> SimulationResult:
    """Simulate the MuJoCo rod for ``duration`` seconds of the drive u_g = u_amp cos(2 pi freq t + phase).

    Parameters
    ----------
    params : SystemParameters
    duration : float
        Simulated time after the start (after the hold for ``start='hold'``) [s], > 0.
    start : {'auto', 'reduced', 'hold'} or path
        'reduced': start (a), on the reduced model's settled orbit (or on ``initial``, a
        ``reduced.dynamics.TipInitialState``); 'hold': start (b), hold ell = ``ell_hold`` for ``hold_time``
        seconds while the sleeve drives, then release at a whole period; a path: start (c), a state saved by
        :func:`save_state` (its model structure, with the physics of ``params``: continuation in a
        parameter); 'auto': (a) if the reduced model is sustained for these parameters, else (b).
    n_segments, timestep : int, float
        N and the MuJoCo step h [s] (ignored if ``settings`` is given); h is shortened so that a drive period
        is a whole number of samples and steps.
    samples_per_period : int
        Output samples per period.
    ell_hold : float, optional
        External length held in start (b) [m]; default: the asymptotic counter-phase ell_m^-, capped at 0.9 L.
    state_out : path, optional
        Save the final state here (to continue with start (c)).
    model_out : path, optional
        Write the compiled MJCF used by the run.
    sample_callback : callable(Simulation), optional
        Called at every output sample (after ``mj_forward``), e.g. to render frames (:mod:`mjsim.render`).
    saved : dict, optional
        A state as :func:`load_state` returns it (or an :class:`~reduced.engine.EngineState`'s MuJoCo
        payload), used as start (c) without a file; ``start`` is then ignored.
    whole_periods : bool
        Extend the run (by less than a period) so it ends at drive phase 0 (u_g = u_amp, u_g' = 0), where
        sweeps and protocols change the frequency or amplitude.

    Returns
    -------
    SimulationResult
        engine 'mujoco'; ``extra``: tracking_error, vx_tip, vy_tip, moment (exit bending moment M [N m]),
        axial_contact_force (measured configurational force: guide contact forces on the rod along the
        sleeve axis [N]), eshelby_from_moment (M^2/(2B) [N]), lateral_contact_force [N],
        exit_contact_height [m] (highest loaded guide contact above the flare vertex; nan if none),
        max_penetration [m], energy [J]; ``metadata``: wall_time, sim_time, n_segments, timestep, start, ...; ``final_state``:
        an :class:`~reduced.engine.EngineState` whose payload is the full MuJoCo state.
    """
    if not (isinstance(duration, (int, float)) and duration > 0 and math.isfinite(duration)):
        raise ValueError(f"duration = {duration!r} must be a positive number of seconds")
    if not (isinstance(samples_per_period, (int, np.integer)) and 1 <= samples_per_period <= 10000):
        raise ValueError(f"samples_per_period = {samples_per_period!r} is outside the allowed range [1, 10000]")
    # the same output cap as the reduced engine (a MuJoCo sample row holds ~20 observables)
    from reduced.dynamics import _check_duration
    _check_duration(duration, params.freq, int(samples_per_period))
    if saved is None and isinstance(start, str) and start not in ("auto", "reduced", "hold") \
            and not Path(start).exists():
        raise ValueError(f"start = {start!r} is neither 'auto', 'reduced', 'hold' nor an existing state file")
    if start == "hold" and not (math.isfinite(hold_time) and hold_time >= 0):
        raise ValueError(f"hold_time = {hold_time!r} s must be >= 0")
    if settings is None:
        settings = ModelSettings(n_segments=n_segments, timestep=timestep)
    spp = int(samples_per_period)
    nominal_h = settings.timestep      # the requested step, before trimming to whole samples per period
    steps_per_sample, h = _trimmed_step(params, settings.timestep, spp)
    settings = settings.replace(timestep=h)
    start_info: dict = {}
    if saved is not None:
        start_used = "saved"
        start_info["file"] = saved.get("file")
    elif isinstance(start, Path) or (isinstance(start, str) and start not in ("auto", "reduced", "hold")):
        saved = load_state(start)
        start_used = "saved"
        start_info["file"] = str(start)
    elif start == "auto":
        if initial is None:
            initial, red = reduced_orbit_state(params, settle_periods)
            start_info["reduced_outcome"] = red.outcome
        start_used = "reduced" if initial is not None else "hold"
    else:
        start_used = start
        if start == "reduced" and initial is None:
            initial, red = reduced_orbit_state(params, settle_periods)
            if initial is None:
                raise ValueError(f"start = 'reduced' but the reduced model is {red.outcome} for these parameters")

    wall0 = time.perf_counter()
    if start_used == "saved":
        # the saved state fixes the model's structure (N, root, guide, ell0); the physics is ``params``,
        # so a state can be carried over to a rebuilt model with other masses (continuation)
        # trim the requested step (not the saved, already trimmed one: continuation would shrink it)
        k = max(1, int(math.ceil(params.period / spp / nominal_h - 1e-9)))
        if k != steps_per_sample or abs(h - params.period / (spp * k)) > 0:
            steps_per_sample = k
            h = params.period / (spp * k)
        built = build_model(params, saved["settings"].replace(timestep=h), ell=saved["ell0"])
        sim = Simulation(built, 0.0)
        sim.set_state(saved["state"])
        # keep the drive continuous when the frequency changes (continuation in freq): the new clock
        # starts where the new drive has the old drive's phase, omega' t' = omega t + phase
        old = saved["params"]
        if old.freq != params.freq or saved["phase"] != 0.0:
            sim.d.time = (old.omega * saved["time"] + saved["phase"]) / params.omega
        # (same drive: the saved clock is kept bit for bit; the runs are sensitive to 1-ulp changes)
        start_info.update({"saved_time": saved["time"], "saved_freq": old.freq})
    elif start_used == "reduced":
        ell_a = elastica.tip_state(initial.x, initial.y, params.bending_stiffness).ell
        settings = _root_for(settings, params, ell_a)
        built = build_model(params, settings, ell=ell_a)
        sim = Simulation(built, 0.0)
        sim.set_reduced_state(initial.x, initial.y, initial.vx, initial.vy,
                              t_start=(initial.phase % (2 * math.pi)) / params.omega)
        start_info.update({"x_tip": initial.x, "y_tip": initial.y, "vx_tip": initial.vx, "vy_tip": initial.vy,
                           "phase": initial.phase, "ell": ell_a})
    else:
        if ell_hold is None:
            ell_hold = default_ell_hold(params)
        settings = _root_for(settings, params, ell_hold)
        built = build_model(params, settings, ell=ell_hold)
        sim = Simulation(built, 0.0)
        sim._pen_limit = run.penetration_limit * params.rod_thickness   # the hold is guarded alike
        mujoco.mj_resetData(sim.m, sim.d)
        sim.d.qpos[built.sleeve_qpos] = params.u_amp
        sim.d.eq_active[built.hold_equality] = 1
        mujoco.mj_forward(sim.m, sim.d)
        n_hold = int(round(hold_time / params.period)) * spp * steps_per_sample
        ok = sim.step(n_hold)
        sim.d.eq_active[built.hold_equality] = 0
        start_info.update({"ell_hold": ell_hold, "hold_time": n_hold * h, "hold_ok": ok})
    sim._pen_limit = run.penetration_limit * params.rod_thickness
    if model_out is not None:
        Path(model_out).parent.mkdir(parents=True, exist_ok=True)
        Path(model_out).write_text(built.xml())

    ds = built.ds          # from the built model: a saved start keeps its own N whatever n_segments says
    inj = run.injection_length if run.injection_length is not None else injection_length(ds)
    ejl = params.rod_length - built.settings.rigid_root_segments * ds
    root_history = [(0.0, int(built.settings.rigid_root_segments))]
    n_samples = int(math.ceil(duration / (steps_per_sample * h) - 1e-9))
    t0 = sim.d.time
    if whole_periods:
        # starts and saved states lie on the sample grid of the drive phase: round up to phase 0
        k_now = int(round(((params.omega * t0 + sim.phase) % (2 * math.pi)) / (2 * math.pi / spp)))
        n_samples += (spp - (k_now + n_samples) % spp) % spp
    rows = []
    mujoco.mj_forward(sim.m, sim.d)
    rows.append(sim.observe())
    if sample_callback is not None:
        sample_callback(sim)
    outcome, message, t_event = "sustained", "sustained: the rod stayed suspended for the whole run", None
    report_every = max(1, n_samples // 20)
    for k in range(n_samples):
        ok = sim.step(steps_per_sample) if sim.failure is None else False
        if ok:
            sim.failure = sim.tunnelled()
            ok = sim.failure is None
        if not ok:
            outcome, message, t_event = "diverged", sim.failure, sim.d.time
            break
        mujoco.mj_forward(sim.m, sim.d)
        obs = sim.observe()
        rows.append(obs)
        if sample_callback is not None:
            sample_callback(sim)
        if obs["ell"] > ejl - ROOT_RELEASE_AHEAD and built.settings.root_inner_length is not None \
                and built.settings.rigid_root_segments > 1:
            # the rod climbs toward the rigid root's top: give the root's top segments back to the chain
            sim = shorten_root(sim, obs["ell"] + max(built.settings.root_inner_length, 2 * ROOT_RELEASE_AHEAD))
            if sim.built is not built:
                built = sim.built
                ejl = params.rod_length - built.settings.rigid_root_segments * ds
                root_history.append((float(sim.d.time - t0), int(built.settings.rigid_root_segments)))
        if obs["ell"] < inj:
            outcome, t_event = "injected", sim.d.time
            message = f"injected: external length fell below {inj:.4g} m"
            break
        if obs["ell"] > ejl:
            t_event = sim.d.time
            if built.settings.rigid_root_segments > 1:   # a model limit, not the rod leaving the sleeve
                outcome = "diverged"
                message = (f"diverged: the rigid root reached the exit (ell > L - n_root ds = {ejl:.4g} m); "
                           "rebuild with a shorter ModelSettings.rigid_root_segments")
            else:
                outcome = "ejected"
                message = f"ejected: external length exceeded L - ds = {ejl:.4g} m"
            break
        if progress and k % report_every == 0:
            print(f"  t = {sim.d.time - t0:8.3f} s  ell = {obs['ell']:.5f} m  wall = {time.perf_counter() - wall0:.1f} s",
                  flush=True)
    wall = time.perf_counter() - wall0
    if state_out is not None:
        save_state(sim, state_out)
    mujoco.mj_forward(sim.m, sim.d)
    final = engine_state(sim, origin={"start": start_used, **{k: v for k, v in start_info.items()
                                                             if isinstance(v, (str, int, float))}})
    cols = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    t = cols.pop("t")
    main = {k: cols.pop(k) for k in ("ell", "theta_tip", "x_tip", "y_tip", "u_sleeve")}
    meta = {
        "wall_time": wall, "sim_time": float(sim.d.time - t0), "n_segments": built.settings.n_segments,
        "timestep": h, "start": start_used, "start_info": start_info, "ds": built.ds,
        "integrator": built.settings.integrator, "solver": built.settings.solver,
        "hinge_damping": built.settings.hinge_damping, "guide": asdict(built.settings.guide),
        "injection_length": inj, "samples_per_period": spp, "phase": sim.phase,
        "mujoco_version": mujoco.__version__, "versions": _versions(), "damper": "xfrc_applied -c(ell) v_tip, c = 2 zeta sqrt(3 m B / ell^3)",
        "max_penetration": sim.max_penetration,
        "rigid_root_segments": built.settings.rigid_root_segments,
        "rigid_root_history": root_history,   # (t - t_start [s], n_root) at the start and at each release
        "ell_cap": params.rod_length - built.settings.rigid_root_segments * built.ds,
    }
    return SimulationResult(t=t, **main, outcome=outcome, message=message, params=params, engine="mujoco",
                            t_event=None if t_event is None else float(t_event), extra=cols, metadata=meta,
                            final_state=final)


def eshelby_static(ell: float = 0.4, tip_force: float = 5.0, *, n_segments: Optional[int] = None,
                   params: Optional[SystemParameters] = None, **kwargs) -> dict:
    """Static emergent configurational force (:func:`mjsim.validation.eshelby_static`), for the CLI.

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
    from . import validation
    base = params if params is not None else get_preset("exp130")
    n = 80 if n_segments is None else int(n_segments)
    if not (4 <= n <= 640):
        raise ValueError(f"n_segments = {n_segments!r} is outside the allowed range [4, 640]")
    ds = base.rod_length / n
    L = ell + 0.15
    short = base.replace(rod_length=L, rod_mass=base.rod_density * L)
    guide = kwargs.pop("guide", None) or GuideSettings()
    settings = kwargs.pop("settings", None) or ModelSettings(n_segments=max(4, int(round(L / ds))), guide=guide)
    return validation.eshelby_static(ell, tip_force, short, settings, **kwargs)
