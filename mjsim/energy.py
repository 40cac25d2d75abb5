"""Where the rod's energy goes: a per-period dissipation audit of a sustained MuJoCo run.

Over whole drive periods of a sustained state the energy balance of the rod and tip (the sleeve left
out: its stiff servo loses energy to the integrator, which says nothing about the rod) is

    W_sleeve + W_damper = Delta E_rod + D,

with W_sleeve the work of the sleeve on the rod (the lateral force it applies through the guide contacts
and the root's slide joint, times the sleeve's velocity: the sleeve only translates, so nothing else does
work), W_damper < 0 the work of the reduced model's tip damper c(ell) v, Delta E_rod the change of the
rod's mechanical energy (absolute kinetic, gravity, hinge springs) and D what nothing in the reduced model
dissipates: the contacts' damping (solref damping ratio 1: every node that loads and unloads at the exit
loses energy) and the discrete integrator's numerical damping of the rod. D / |W_damper| times zeta is
the extra tip damping ratio zeta_extra a reduced model would need to dissipate as much (an energy
equivalence: exact for the dissipated power, approximate for where it acts). The integrator's share is
estimated as zeta_num = pi f h, its free-decay damping measured on the clamped chain
(``benchmarks/bench_validation.txt``).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional

import mujoco
import numpy as np

from reduced.engine import OrbitStart
from reduced.parameters import SystemParameters
from .builder import ModelSettings, build_model
from .engine import MujocoEngine
from .simulation import Simulation

__all__ = ["DissipationAudit", "dissipation_audit"]


@dataclass(frozen=True)
class DissipationAudit:
    """Energy balance over ``periods`` whole periods [J, -]."""

    freq: float               # [Hz]
    periods: int
    work_sleeve: float        # [J] work of the sleeve on the rod
    work_damper: float        # [J] (< 0)
    delta_energy: float       # [J]
    dissipated: float         # D [J]
    zeta: float               # the tip damper's zeta [-]
    zeta_extra: float         # zeta * D / |W_damper| [-]
    zeta_numerical: float     # pi f h [-], the integrator's estimated share
    zeta_contacts: float      # zeta_extra - zeta_numerical [-]
    outcome: str
    ell_mean: float           # [m]
    timestep: float           # [s]
    n_segments: int

    def to_dict(self) -> dict:
        return asdict(self)


def dissipation_audit(params: SystemParameters, periods: int = 10, *, n_segments: int = 80,
                      timestep: float = 1e-4, settle_seconds: float = 4.0,
                      settings: Optional[ModelSettings] = None) -> DissipationAudit:
    """Settle ``settle_seconds`` from the reduced orbit, then audit ``periods`` whole periods step by step.

    The sleeve's power is evaluated after every step (forces and velocities of the same state) and
    integrated by the trapezoid rule; the damper's work uses the force and velocity of each step's start.
    ``settings`` (e.g. a graded chain) replaces ``n_segments`` and ``timestep`` when given.
    """
    if settings is None:
        settings = ModelSettings(n_segments=n_segments, timestep=timestep)
    eng = MujocoEngine(settings=settings)
    res0 = eng.run(params, settle_seconds, OrbitStart(), whole_periods=True)
    if res0.outcome != "sustained":
        raise ValueError(f"the chain is {res0.outcome} during the settle at {params.freq} Hz; nothing to audit")
    pl = res0.final_state.payload
    built = build_model(params, pl["settings"], ell=pl["ell0"])
    sim = Simulation(built, 0.0)
    sim.set_state(pl["state"])
    m, d = sim.m, sim.d
    h = m.opt.timestep
    n = int(round(periods * params.period / h))
    dof = built.sleeve_dof
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rod_0")

    def sleeve_power() -> float:
        """Lateral force of the sleeve on the rod (root joint + guide contacts) times the sleeve velocity."""
        mujoco.mj_rnePostConstraint(m, d)
        fx = float(d.cfrc_int[root, 3]) + sim._guide_contact_forces()[1]
        return fx * float(d.qvel[dof])

    mujoco.mj_forward(m, d)
    e0 = sim.rod_energy()
    p_prev = sleeve_power()
    w_sleeve = w_damp = 0.0
    ells = []
    for k in range(n):
        sim._apply_controls()                       # drive feed-forward and the tip damper at t_k
        f = sim._tip_xfrc[:3].copy()
        v_tip = sim._v6[3:].copy()                  # the tip's velocity the damper used
        w_damp += float(f @ v_tip) * h
        mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        p_now = sleeve_power()
        w_sleeve += 0.5 * (p_prev + p_now) * h
        p_prev = p_now
        if k % 100 == 0:
            ells.append(sim.ell)
    e1 = sim.rod_energy()
    dissipated = w_sleeve + w_damp - (e1 - e0)
    zeta_extra = params.zeta * dissipated / abs(w_damp)
    zeta_num = math.pi * params.freq * h
    return DissipationAudit(params.freq, periods, w_sleeve, w_damp, e1 - e0, dissipated, params.zeta, zeta_extra,
                            zeta_num, zeta_extra - zeta_num, "sustained" if sim.ell > 0.02 else "injected",
                            float(np.mean(ells)), h, built.settings.n_segments)
