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

:func:`exit_dissipation` measures the contacts' part of D alone, sample by sample along the orbit: the work of
the guide's contact forces on the relative motion of rod and guide (an ideal frictionless contact does none)
less the change of the energy stored in their penetration. Binned by the tip rotation theta_L and divided by
the sliding rate's square, it is the drag the orbit's contacts exert where a steady pull
(:mod:`mjsim.pull`) would measure it, together with what no pull excites.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional

import mujoco
import numpy as np

from reduced.engine import OrbitStart
from reduced.parameters import ParameterError, SystemParameters, check_positive
from .builder import ModelSettings, build_model
from .engine import MujocoEngine
from .simulation import ContactLedger, Simulation

__all__ = ["DissipationAudit", "dissipation_audit", "ExitDissipation", "exit_dissipation", "settled_on_orbit"]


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
    contacts: float = math.nan   # [J] the guide contacts' own dissipation over the same steps (exit_dissipation's
    #                              measure); D - contacts is the integrator's

    def to_dict(self) -> dict:
        return asdict(self)


def settled_on_orbit(params: SystemParameters, settings: ModelSettings, settle_seconds: float) -> Simulation:
    """The chain ``settings`` settled ``settle_seconds`` (to a whole period) from the reduced orbit at
    ``params.freq``, as a Simulation at its final state to step on by hand. Raises ValueError when the chain
    does not stay up through the settle."""
    res = MujocoEngine(settings=settings).run(params, settle_seconds, OrbitStart(), whole_periods=True)
    if res.outcome != "sustained":
        raise ValueError(f"the chain is {res.outcome} during the settle at {params.freq} Hz")
    pl = res.final_state.payload
    sim = Simulation(build_model(params, pl["settings"], ell=pl["ell0"]), 0.0)
    sim.set_state(pl["state"])
    return sim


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
    sim = settled_on_orbit(params, settings, settle_seconds)
    built = sim.built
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
    ledger = ContactLedger(sim)
    w_sleeve = w_damp = 0.0
    ells = []
    for k in range(n):
        sim._apply_controls()                       # drive feed-forward and the tip damper at t_k
        f = sim._tip_xfrc[:3].copy()
        v_tip = sim._v6[3:].copy()                  # the tip's velocity the damper used
        w_damp += float(f @ v_tip) * h
        v_before = d.qvel.copy()
        mujoco.mj_step(m, d)
        ledger.add_step(v_before, h)
        mujoco.mj_forward(m, d)
        p_now = sleeve_power()
        w_sleeve += 0.5 * (p_prev + p_now) * h
        p_prev = p_now
        if k % 100 == 0:
            ells.append(sim.ell)
    e1 = sim.rod_energy()
    contacts = ledger.take()
    dissipated = w_sleeve + w_damp - (e1 - e0)
    zeta_extra = params.zeta * dissipated / abs(w_damp)
    zeta_num = math.pi * params.freq * h
    return DissipationAudit(params.freq, periods, w_sleeve, w_damp, e1 - e0, dissipated, params.zeta, zeta_extra,
                            zeta_num, zeta_extra - zeta_num, "sustained" if sim.ell > 0.02 else "injected",
                            float(np.mean(ells)), h, built.settings.n_segments, contacts)


@dataclass(frozen=True)
class ExitDissipation:
    """The guide contacts' dissipation along a sustained orbit (:func:`exit_dissipation`; SI units).

    Arrays hold one entry per sample interval (``samples_per_period`` per period): ``t`` its end [s], ``ell``
    [m] and ``theta_tip`` [rad] there, ``ell_rate`` d ell/dt [m/s] (central differences of ``ell``) and
    ``power`` the contacts' dissipated power averaged over the interval [W].
    """

    freq: float
    periods: int
    timestep: float
    t: np.ndarray
    ell: np.ndarray
    theta_tip: np.ndarray
    ell_rate: np.ndarray
    power: np.ndarray
    outcome: str

    @property
    def mean_power(self) -> float:
        """Mean dissipated power over the whole record [W]."""
        return float(np.mean(self.power))

    def drag_by_theta(self, edges) -> list:
        """(mean |theta_L| [rad], drag [N s/m], share of the mean power [-]) for each bin [edges[i], edges[i+1])
        of |theta_L| that holds samples: the bin's dissipated energy over its integral of ell_rate^2, the drag
        that would dissipate as much by sliding alone. Where the contacts also dissipate without sliding (the
        exit's bending rate), the quotient counts that too: bins where the orbit barely slides show it most."""
        th = np.abs(self.theta_tip)
        total = float(np.sum(self.power))
        out = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            s = (th >= lo) & (th < hi)
            if s.any():
                v2 = float(np.sum(self.ell_rate[s] ** 2))
                out.append((float(th[s].mean()), float(np.sum(self.power[s])) / v2 if v2 > 0 else math.nan,
                            float(np.sum(self.power[s])) / total if total else math.nan))
        return out

    def to_dict(self) -> dict:
        return {"freq": self.freq, "periods": self.periods, "timestep": self.timestep, "outcome": self.outcome,
                "mean_power": self.mean_power,
                **{k: getattr(self, k).tolist() for k in ("t", "ell", "theta_tip", "ell_rate", "power")}}


def exit_dissipation(params: SystemParameters, periods: int = 20, *, settle_seconds: float = 4.0,
                     settings: Optional[ModelSettings] = None, samples_per_period: int = 400) -> ExitDissipation:
    """The guide contacts' dissipation along the chain's orbit: settle ``settle_seconds`` from the reduced
    orbit (as :func:`dissipation_audit`), then step ``periods`` whole periods one step at a time, summing
    :meth:`mjsim.simulation.Simulation.guide_contact_power` over each sample interval, less the change of
    the energy stored in the contacts' penetration over it.

    Parameters
    ----------
    params : SystemParameters
        The rod and drive (a sustained state at ``params.freq``).
    periods : int
        Whole drive periods recorded (>= 1).
    settle_seconds : float
        Run from the reduced orbit before the record [s] (> 0).
    settings : ModelSettings
        The chain's numerics (default: ``ModelSettings()``).
    samples_per_period : int
        Sample intervals per period (>= 8; each at least one step).
    """
    check_positive("settle_seconds", settle_seconds, "s")
    if not (isinstance(periods, int) and periods >= 1):
        raise ParameterError(f"periods = {periods!r} must be an integer >= 1")
    if not (isinstance(samples_per_period, int) and samples_per_period >= 8):
        raise ParameterError(f"samples_per_period = {samples_per_period!r} must be an integer >= 8")
    settings = settings or ModelSettings()
    sim = settled_on_orbit(params, settings, settle_seconds)
    m, d = sim.m, sim.d
    h = m.opt.timestep
    every = max(1, int(round(params.period / (samples_per_period * h))))
    n = every * int(round(periods * params.period / (every * h)))
    mujoco.mj_forward(m, d)
    ledger = ContactLedger(sim)
    rows = []
    for k in range(n):
        sim._apply_controls()
        v_before = d.qvel.copy()
        mujoco.mj_step(m, d)
        ledger.add_step(v_before, h)
        if (k + 1) % every == 0:
            mujoco.mj_forward(m, d)
            rows.append((d.time, sim.ell, sim.observe()["theta_tip"], ledger.take() / (every * h)))
    a = np.array(rows)
    return ExitDissipation(params.freq, periods, h, a[:, 0], a[:, 1], a[:, 2], np.gradient(a[:, 1], a[:, 0]), a[:, 3],
                           "sustained" if sim.ell > 0.02 else "injected")
