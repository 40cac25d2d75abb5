"""Where a MuJoCo run starts: the reduced orbit's state, the step trimmed to whole samples per period,
and the model settings a run starting at a given ell compiles."""
from __future__ import annotations

import math

from reduced import elastica
from reduced.engine import OrbitStart, default_ell_hold, orbit_tip_state
from reduced.parameters import SystemParameters
from .builder import ModelSettings
from .root import root_for

__all__ = ["reduced_orbit_state", "trimmed_step", "start_ell", "run_settings", "SAMPLES_PER_PERIOD"]

#: Samples per period when none are given (multiple of 4: includes t = k/f, (k + 1/4)/f, (k + 1/2)/f).
SAMPLES_PER_PERIOD = 100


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


def trimmed_step(params: SystemParameters, timestep: float, samples_per_period: int) -> tuple[int, float]:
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
    _, h = trimmed_step(params, settings.timestep, samples_per_period)
    return root_for(settings.replace(timestep=h), params, ell_start)
