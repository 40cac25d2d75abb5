"""Stepping the MuJoCo rod: the drive, the tip damper, the guards and the observables.

The sleeve follows u_g(t) = u_amp cos(omega t + phase) (paper, Eq. of X = x + u_g). With the default
``drive='oscillator'`` (:class:`mjsim.builder.ModelSettings`) it is a heavy free oscillator at omega that
is put back on (u_g, u_g') at the start of every stepping chunk, and MuJoCo runs the chunk (one output
sample) in one ``mj_step(m, d, nstep)`` call; with ``drive='servo'`` the position actuator
``sleeve_drive`` (PD with velocity feed-forward in ``sleeve_drive_velocity`` and an inertial feed-forward
M u_g'' applied to the slide) is driven from Python at every step. The tip damper of the reduced model,
c(ell) = 2 zeta sqrt(3 m B / ell^3) (paper, after Eq. boundcond), acts on the tip mass's absolute
velocity as an applied force (``xfrc_applied``); ell is the measured external length and m the reduced
model's damper mass (its lateral mass, or the paper's m_L + gamma L with ``damper_mass='paper'``). The
servo drive updates the damper at every step; the oscillator drive at the start
of every chunk, holding -c v for the chunk: over a sample of 1/100 period that lags the force by
omega dt / 2 = 0.031 rad, which changes the work it dissipates by 5e-4 of itself and adds a stiffness of
~3e-4 of the rod's lateral 3B/ell^3 (benchmarks/bench_stepping.txt measures the effect on the heights).
Nothing here knows about configurational forces: the force at the exit emerges
from the guide's contact forces, recorded as ``axial_contact_force`` (their normal forces summed along
the sleeve axis); ``eshelby_from_moment`` is M^2/(2B) from the chain's own exit moment, the quantity
the reduced model calls its configurational force. ``exit_contact_height`` is the height above the flare
vertex of the highest guide contact that carries load.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import mujoco
import numpy as np

from reduced import elastica
from .builder import BuiltModel

__all__ = ["Simulation", "ContactLedger", "GuideContacts", "GUIDE_KINDS", "PENETRATION_LIMIT", "TUNNEL_LIMIT", "CONTACT_FORCE_FLOOR"]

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

#: Chunks per drive period of the oscillator drive when nothing else sets :attr:`Simulation.chunk`.
CHUNKS_PER_PERIOD = 100

#: Normal force [N] above which a guide contact counts as carrying the rod (for the effective exit): the
#: light rod's exit contacts carry ~0.1-10 N; 1e-4 N is below any load that shapes the rod.
CONTACT_FORCE_FLOOR = 1e-4


#: The kinds of guide geom a contact can be with (``GuideContacts.kind`` indexes this), by geom name.
GUIDE_KINDS = ("wall", "flare", "mouth", "roller", "other")


@dataclass(frozen=True)
class GuideContacts:
    """The guide's contacts with the rod over one step (:meth:`Simulation.guide_contacts`), one entry each.

    Attributes
    ----------
    force : numpy.ndarray
        Normal force of the contact [N] (MuJoCo's constraint force, >= 0 for a frictionless contact).
    rate : numpy.ndarray
        J v at the step's mean velocity [m/s]: the rate at which the contact's distance changes; force * rate
        is the contact's power on the relative motion [W] (0 for an ideal contact).
    depth : numpy.ndarray
        Penetration [m] (0 where the geoms are apart).
    height : numpy.ndarray
        Height of the contact point above the exit (the flare's vertex) [m].
    kind : numpy.ndarray
        Index into GUIDE_KINDS of the guide geom touched.
    """

    force: np.ndarray
    rate: np.ndarray
    depth: np.ndarray
    height: np.ndarray
    kind: np.ndarray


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
        self.oscillator = st.drive == "oscillator"
        self.drive_mass = st.sleeve_mass + self.p.tip_mass + self.p.rod_mass
        self.c_coef = 2.0 * self.p.zeta * math.sqrt(3.0 * self.p.bending_stiffness)
        self._v6 = np.zeros(6)
        self._f6 = np.zeros(6)
        self.failure: Optional[str] = None
        self.max_penetration = 0.0
        self._guard_max = 0.0
        # start grace: until ``grace_until`` [s] the penetration guard allows ``grace_limit`` [m] (see
        # mjsim.simulate.START_GRACE); afterwards the normal limit, counted from zero again
        self.grace_until = -math.inf
        self.grace_limit = 0.0
        self._grace = False
        self.tip_force = np.zeros(3)   # extra dead load on the tip (static tests) [N]
        self._node_arr = built.node_geoms
        # sign of a contact's force on the rod by geom pair: +1 (guide, node), -1 (node, guide), 0 otherwise
        ng = built.model.ngeom
        self._sign_table = np.zeros((ng, ng))
        rod = built.rod_contact_geoms
        if len(built.guide_geoms) and len(rod):
            self._sign_table[np.ix_(built.guide_geoms, rod)] = 1.0
            self._sign_table[np.ix_(rod, built.guide_geoms)] = -1.0
        self._guide_kind = np.full(ng, len(GUIDE_KINDS) - 1, dtype=int)
        for gid in built.guide_geoms:
            name = built.model.geom(int(gid)).name
            self._guide_kind[gid] = next((k for k, kind in enumerate(GUIDE_KINDS[:-1]) if f"_{kind}_" in name),
                                         len(GUIDE_KINDS) - 1)
        self._xw = 0.5 * self.p.rod_thickness + st.guide.clearance
        # Collision window: only nodes between WINDOW_BELOW below the exit and the flare top (+ margin)
        # are tested against the guide; it is moved every WINDOW_EVERY steps.
        self._window = None
        if collision_window and not built.clamped:
            ds = built.ds
            self._window = (-max(WINDOW_BELOW, 4.0 * ds), st.guide.flare_height + max(WINDOW_ABOVE, 2.0 * ds))
            self._contype0 = self.m.geom_contype[self._node_arr].copy()
        self._steps = 0
        #: Most steps the oscillator drive runs in one mj_step call (drive phase and damper are set at the
        #: start of each): the steps of 1/CHUNKS_PER_PERIOD of a period; run_mujoco sets one output sample.
        self.chunk = max(1, int(round(self.p.period / (CHUNKS_PER_PERIOD * self.m.opt.timestep))))
        # views and constants of the per-step loop (MjData's arrays are fixed buffers)
        self._ctrl = self.d.ctrl
        self._qfrc = self.d.qfrc_applied
        self._tip_xfrc = self.d.xfrc_applied[built.tip_body]
        self._warning_number = self.d.warning.number
        self._m_lat0, self._m_lat1 = self.p.damper_mass_coefficients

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
        """Drive and damper for the next step (servo) or the next chunk of steps (oscillator)."""
        d = self.d
        u, v, a = self.u_g(d.time)
        b = self.built
        if self.oscillator:
            # back on the drive's orbit (the rod's reaction moved the heavy sleeve by ~1e-9 m since)
            d.qpos[b.sleeve_qpos] = u
            d.qvel[b.sleeve_dof] = v
            self._qfrc[b.sleeve_dof] = 0.0
        else:
            ctrl = self._ctrl
            ctrl[0] = u
            ctrl[1] = v
            self._qfrc[b.sleeve_dof] = self.drive_mass * a
        f = self._tip_xfrc
        f[:3] = self.tip_force
        if self.damper and self.c_coef > 0.0:
            ell = max(self.ell, 1e-3)
            # c = 2 zeta sqrt(3 m_c B / ell^3), m_c the reduced model's damper mass (params.damper_mass)
            c = self.c_coef * math.sqrt(self._m_lat0 + self._m_lat1 * ell) / ell ** 1.5
            v6 = self._v6
            mujoco.mj_objectVelocity(self.m, d, mujoco.mjtObj.mjOBJ_BODY, self.built.tip_body, v6, 0)
            f[0] += -c * v6[3]
            f[1] += -c * v6[4]
            f[2] += -c * v6[5]

    def step(self, n: int = 1) -> bool:
        """Advance ``n`` steps; returns False (and sets ``failure``) when a guard trips.

        Servo drive: controls, damper and guards at every step. Oscillator drive: chunks of at most
        :attr:`chunk` steps, each with the drive phase and the damper set at its start, one
        ``mj_step(m, d, nstep=k)`` and the guards at its end (a warning or a penetration beyond the limit
        ends the run at the chunk's end; penetrations are sampled there); single steps during a start grace."""
        m, d = self.m, self.d
        while n > 0:
            # servo: one step at a time; oscillator: chunks, but single steps during a start grace so the
            # guard sees the start's overlap being pushed out step by step
            k = min(n, self.chunk) if self.oscillator and not self._grace else 1
            if self._window is not None and (k > 1 or self._steps % WINDOW_EVERY == 0):
                self._move_window()
            self._steps += k
            self._apply_controls()
            t_before = d.time          # MuJoCo may auto-reset the data (and its clock) on a bad state
            mujoco.mj_step(m, d, nstep=k)
            if not self._guard(t_before, k):
                return False
            n -= k
        return self._finite()

    def _guard(self, t_before: float, n: int) -> bool:
        """After ``n`` steps from ``t_before``: MuJoCo's warnings, the start grace's end, and the penetration
        of the current contacts against the limit (the grace's while it lasts)."""
        d = self.d
        warn = self._warning_number
        if warn.any():
            w = [mujoco.mjtWarning(i).name for i in np.flatnonzero(warn)]
            span = "the step" if n == 1 else f"the {n} steps"
            self.failure = f"diverged: MuJoCo warning {', '.join(w)} in {span} from t = {t_before:.6f} s"
            return False
        if self._grace and d.time >= self.grace_until:
            self._grace = False          # the start's overlap is resolved: guard from zero again
            self._guard_max = 0.0
        if d.ncon:
            pen = -float(d.contact.dist.min())
            if pen > self._guard_max:
                self._guard_max = pen
                if pen > self.max_penetration:
                    self.max_penetration = pen
                lim = self.grace_limit if self._grace else self._pen_limit
                if pen > lim:
                    self.failure = (f"diverged: penetration {pen * 1e3:.3f} mm exceeds "
                                    f"{lim * 1e3:.3f} mm at t = {d.time:.6f} s")
                    return False
        return True

    def _finite(self) -> bool:
        d = self.d
        if not np.isfinite(d.qpos).all() or not np.isfinite(d.qvel).all():
            self.failure = f"diverged: non-finite state at t = {d.time:.6f} s"
            return False
        return True

    _pen_limit = PENETRATION_LIMIT * 2.04e-3

    def start_grace(self, seconds: float, limit: float) -> None:
        """Allow penetrations up to ``limit`` [m] for the next ``seconds`` [s] (a start's initial overlap)."""
        self.grace_until = self.d.time + seconds
        self.grace_limit = limit
        self._grace = seconds > 0

    def rod_energy(self) -> float:
        """Mechanical energy of rod and tip mass [J]: absolute kinetic energy, gravity (world z), hinge
        springs; MuJoCo's total (mj_energyPos + mj_energyVel, evaluated here rather than at every step) less
        the driven sleeve's kinetic, gravity and (oscillator drive) spring terms, and less the share of the
        weight that gravity compensation cancels (``rod_weight`` < 1). Call after :func:`mujoco.mj_forward`."""
        m, d, b = self.m, self.d, self.built
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        sb = m.dof_bodyid[b.sleeve_dof]
        ms = m.body_mass[sb]
        j = m.dof_jntid[b.sleeve_dof]
        spring = 0.5 * m.jnt_stiffness[j] * (d.qpos[b.sleeve_qpos] - m.qpos_spring[b.sleeve_qpos]) ** 2
        sleeve = 0.5 * ms * d.qvel[b.sleeve_dof] ** 2 - ms * float(np.dot(m.opt.gravity, d.xipos[sb])) + spring
        comp = m.body_gravcomp * m.body_mass
        cancelled = float(np.dot(comp, d.xipos @ m.opt.gravity)) if comp.any() else 0.0
        return float(d.energy[0] + d.energy[1] - sleeve + cancelled)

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
        # exit moment: hinge curvatures q_k / dual_k extrapolated linearly to the exit from the first two
        # nodes whose dual cell lies wholly outside (a hinge straddling the exit carries only
        # the curvature of the part of its cell that is outside)
        sig = b.hinge_s - (p.rod_length - ell)
        q = d.qpos[b.hinge_qpos]
        k_out = np.flatnonzero(sig >= (0.0 if b.clamped else 0.5 * b.hinge_dual))
        if len(k_out) >= 2:
            i1, i2 = k_out[0], k_out[1]
            k1, k2 = q[i1] / b.hinge_dual[i1], q[i2] / b.hinge_dual[i2]   # curvatures at the two hinges
            moment = p.bending_stiffness * (k1 - sig[i1] * (k2 - k1) / (sig[i2] - sig[i1]))
        else:
            moment = 0.0
        axial, lateral, top = self._guide_contact_forces()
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

    def _guide_contact_forces(self) -> tuple[float, float, float]:
        """(axial, lateral, top): the guide's contact forces on the rod summed along the sleeve axis (z) and
        across it (x) [N], and the world height of the highest contact carrying more than
        CONTACT_FORCE_FLOOR [m] (-inf if none). Every guide contact is frictionless (condim 1), so its
        force is its normal force, ``efc_force`` at the contact's row (what ``mj_contactForce`` returns)."""
        d = self.d
        if d.ncon == 0:
            return 0.0, 0.0, -math.inf
        con = d.contact
        g = con.geom
        sgn = self._sign_table[g[:, 0], g[:, 1]]
        adr = con.efc_address
        use = (sgn != 0.0) & (adr >= 0)
        if not use.any():
            return 0.0, 0.0, -math.inf
        fn = d.efc_force[adr[use]]
        frame = con.frame[use]
        s = sgn[use] * fn
        loaded = fn > CONTACT_FORCE_FLOOR
        top = float(con.pos[use][loaded, 2].max()) if loaded.any() else -math.inf
        return float(s @ frame[:, 2]), float(s @ frame[:, 0]), top

    def _guide_rows(self, qvel_before: np.ndarray):
        """(mask of the guide's contacts in d.contact, their efc rows, J v_mid over all efc rows), or None."""
        m, d = self.m, self.d
        if d.ncon == 0 or d.nefc == 0:
            return None
        con = d.contact
        g = con.geom
        adr = con.efc_address
        use = (self._sign_table[g[:, 0], g[:, 1]] != 0.0) & (adr >= 0)
        if not use.any():
            return None
        jv = np.empty(d.nefc)
        mujoco.mj_mulJacVec(m, d, jv, 0.5 * (qvel_before + d.qvel))
        return use, adr[use], jv

    def guide_contact_power(self, qvel_before: np.ndarray) -> tuple[float, float]:
        """(power, stored) of the guide's contacts over the step just taken (call right after ``mj_step``,
        with the velocities it started from): the power of their forces on the relative motion of rod and
        guide, sum_i f_i (J_i v_mid) [W], at the step's mean velocity v_mid = (v_before + v_after) / 2 (the
        kinetic-energy change of a step is h v_mid . F), and the energy stored in their penetration,
        sum_i f_i r_i / 2 [J] (a contact's force grows linearly with its depth r). The guide is frictionless
        and J is the relative Jacobian, so an ideal contact does no work: what the power integrates to, less
        the stored energy's change, is what the contacts dissipate (their solref damping). Both are
        evaluated in the state the step started from (its contacts and forces)."""
        got = self._guide_rows(qvel_before)
        if got is None:
            return 0.0, 0.0
        use, rows, jv = got
        f = self.d.efc_force[rows]
        return float(f @ jv[rows]), 0.5 * float(f @ np.maximum(-self.d.contact.dist[use], 0.0))

    def guide_contacts(self, qvel_before: np.ndarray) -> "GuideContacts":
        """The guide's contacts one by one over the step just taken (the terms that
        :meth:`guide_contact_power` sums; call it the same way)."""
        got = self._guide_rows(qvel_before)
        if got is None:
            e = np.zeros(0)
            return GuideContacts(e, e, e, e, np.zeros(0, dtype=int))
        use, rows, jv = got
        con = self.d.contact
        z0 = self.d.site_xpos[self.built.exit_site][2]
        g = con.geom[use]
        guide = np.where(self._sign_table[g[:, 0], g[:, 1]] > 0.0, g[:, 0], g[:, 1])
        return GuideContacts(force=self.d.efc_force[rows].copy(), rate=jv[rows].copy(),
                             depth=np.maximum(-con.dist[use], 0.0), height=con.pos[use, 2] - z0,
                             kind=self._guide_kind[guide])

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


class ContactLedger:
    """Running count of what the guide's contacts dissipate (:meth:`Simulation.guide_contact_power`): their
    work on the relative motion, step by step, less the change of the energy stored in their penetration.
    Create it and call :meth:`take` where ``mj_forward`` has just run (the stored energy is then the current
    state's); call :meth:`add_step` right after every step."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        self.work = 0.0                                       # [J] since the last take
        self.stored = sim.guide_contact_power(sim.d.qvel)[1]  # [J] at the last take

    def add_step(self, qvel_before: np.ndarray, h: float) -> None:
        """Add the step just taken from velocities ``qvel_before``, of length ``h`` [s]."""
        self.work += self.sim.guide_contact_power(qvel_before)[0] * h

    def take(self) -> float:
        """The energy the contacts dissipated since the last take [J]; starts the next count."""
        stored = self.sim.guide_contact_power(self.sim.d.qvel)[1]
        dissipated = -(self.work + stored - self.stored)
        self.work, self.stored = 0.0, stored
        return dissipated
