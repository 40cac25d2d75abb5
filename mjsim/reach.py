"""How far above the exit the guide touches the rod on its orbit: the reach of the guide's contacts.

The paper's rod is free above the sleeve's exit. The chain's guide can touch it higher up: on the flare
it wraps (``reduced.flare`` models that: the rod lies on the flare from the vertex up to where the
curvatures match). The default flare ends 50 mm above the exit; a lip that rises far beside the free rod
(the capsule exit's half circle of radius R_f, 0.6 m tall) is wrapped far up: on the light rod's 2 Hz orbit
its loaded contacts reach 0.24 m, in patches apart from the exit's, and the reduced model's wrap of the same
lip reaches 0.19 m. :func:`contact_reach` settles the chain on its orbit and samples its guide contacts by
height over whole periods.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from reduced.parameters import ParameterError, SystemParameters

from .builder import ModelSettings
from .energy import settled_on_orbit

__all__ = ["ContactReach", "contact_reach"]


@dataclass(frozen=True)
class ContactReach:
    """Where the guide's loaded contacts sit on the chain's orbit (samples every ``every`` steps).

    Attributes
    ----------
    freq : float
        Drive frequency f [Hz].
    above : float
        The height above the exit [m] that counts as "far" (``far_*``).
    ell_mean : float
        Mean external length over the sampled periods [m].
    height_p50, height_p90, height_max : float
        Median, 90th percentile and largest height above the exit of the highest loaded contact [m].
    far_fraction : float
        Share of the samples with a loaded contact higher than ``above``.
    far_force : float
        Mean normal force of the contacts higher than ``above`` [N] (zero where none).
    samples : int
    """

    freq: float
    above: float
    ell_mean: float
    height_p50: float
    height_p90: float
    height_max: float
    far_fraction: float
    far_force: float
    samples: int

    def to_dict(self) -> dict:
        return asdict(self)


def contact_reach(params: SystemParameters, settings: ModelSettings, *, settle_seconds: float = 6.0,
                  periods: int = 4, above: float = 0.03, every: int = 10, load: float = 1e-3) -> ContactReach:
    """Settle the chain ``settle_seconds`` from the reduced orbit at ``params.freq``, then sample its guide
    contacts every ``every`` steps over ``periods`` whole periods. A contact is loaded above ``load`` [N].

    Raises ParameterError for a non-positive ``settle_seconds``, ``periods`` or ``every``, and ValueError
    when the chain does not stay up through the settle or a guard trips after it.
    """
    for name, v in (("settle_seconds", settle_seconds), ("periods", periods), ("every", every)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} = {v!r} must be > 0")
    sim = settled_on_orbit(params, settings, settle_seconds)
    samples = int(round(periods * params.period / sim.m.opt.timestep)) // every
    top, far, ells = [], [], []
    for _ in range(samples):
        # every - 1 steps in the engine's guarded chunks, then one whose contacts are sampled
        ok = sim.step(every - 1)
        v_before = sim.d.qvel.copy()
        if not (ok and sim.step(1)):
            raise ValueError(f"the chain failed on its orbit at {params.freq} Hz: {sim.failure}")
        c = sim.guide_contacts(v_before)
        loaded = c.force > load
        top.append(c.height[loaded].max() if loaded.any() else math.nan)
        far.append(c.force[loaded & (c.height > above)].sum())
        ells.append(sim.ell)
    top, far = np.array(top), np.array(far)
    p50, p90, pmax = np.nanpercentile(top, [50, 90, 100])
    return ContactReach(float(params.freq), float(above), float(np.mean(ells)), float(p50), float(p90), float(pmax),
                        float(np.mean(far > 0.0)), float(far.mean()), int(top.size))
