"""The rigid root: the straight inner rod as one prismatic body, sized at the start, released on the way up.

Between zero-clearance walls the inner rod carries no bending, so only the rod that can touch the guide
needs to be a chain of hinges; that is what makes the model fast (``benchmarks/bench_mujoco.txt``).
"""
from __future__ import annotations

import math

import mujoco

from reduced.parameters import SystemParameters
from .builder import ModelSettings, build_model
from .simulation import Simulation

__all__ = ["shorten_root", "root_for", "ROOT_MARGIN", "ROOT_RELEASE_AHEAD"]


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
    new._guard_max, new.grace_until, new.grace_limit, new._grace = (sim._guard_max, sim.grace_until,
                                                                     sim.grace_limit, sim._grace)
    new._pen_limit = sim._pen_limit
    new._steps = sim._steps
    new.chunk = sim.chunk
    mujoco.mj_forward(m1, d1)
    return new


def root_for(settings: ModelSettings, params: SystemParameters, ell_start: float) -> ModelSettings:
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
