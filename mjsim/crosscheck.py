"""The cross-check: suspended height and island edges, the MuJoCo chain against the reduced model.

Two rods (SI units, paper symbols):

* the **light rod** (m_L = 195 g, gamma L = 2 g): the reduced model's own limit, where the engines must
  agree. Heights at each of ``height_freqs`` start both engines from the *same* reduced-model state (its
  settled orbit, or where no fresh orbit exists, its continuation from ``protocol_freq``), and the edges
  of the low-frequency island come from protocol (ii) up and down from ``protocol_freq`` (0.05 Hz every
  15 s after a 60 s hold), both engines from the same settled orbit, as distributions over
  ``ensemble`` starts perturbed by k * 1e-9 m at the tip.
* the **real rod** (exp130: m_L = 130 g, gamma L = 67 g): MuJoCo from mass continuation (one per
  ensemble member, which also measures that route's reliability), against the reduced model under
  ``paper``, ``rayleigh``, ``elastica`` (reduced.lumping) and ``none`` lumping, plus the uniform Delta m that reproduces the chain's
  ell_mean at each frequency.

The light rod's height residual gets an error budget (:func:`error_budget`): the effective exit (the
highest loaded guide contact above the flare vertex, measured), the integrator's damping (the reduced
model rerun with zeta + zeta_num, zeta_num = pi f h measured by free decay in
``benchmarks/bench_validation.txt``), the 2 g rod's distributed inertia (reduced model under
``rayleigh``), the guide's flare (the reduced model with ``reduced.flare``), and the chain's ds (a run at 2N).

The light rod's edges get an account of their own (:func:`exit_drag_edges`): the axial force the chain's tip
feels beyond the reduced model's is fitted on the chain's own trajectory (:func:`reduced.detent.fit_exit_force`,
a run from the ringdown's start at ``exit_fit_freq``), and the reduced model with the flare and that fitted exit
(its drag alone, and drag with cell ripple) runs the same protocols, as does the reduced model with the sliding
drag measured by pulling the rod through the guide (tabulated in ell and theta_L as measured), and with every
channel at once (pulled drag, fitted ripple and what the fit leaves below 25 Hz, over ripple phases and tone
seeds). Nothing in it is fitted to an edge. The
same fit on the reduced model's own trajectory (with the flare) is its null control. :func:`orbit_widths` follows
how wide each protocol run's orbit grows, step by step, before the loss (``benchmarks/bench_edge_widths.txt``:
both engines lose the rod once it swings 110-220 mm, the chain at a lower frequency).

Everything is a set of tasks for :func:`reduced.execution.run_tasks` (local processes, or Dask), stored
in the output directory and resumable. :func:`write_report` turns the store into ``crosscheck.json``,
``report.md`` and figures.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from reduced.detent import DRAG_POINTS_MAX, DRAG_ROWS_MAX, Detent
from reduced.ensemble import ENSEMBLE_KINDS, distribution, members
from reduced.engine import EngineState, MassContinuationStart, OrbitStart, ReducedEngine, orbit_tip_state
from reduced.execution import Task, run_tasks
from reduced.flare import Flare
from reduced.io import write_json
from reduced.parameters import (ParameterError, SystemParameters, check_rule_damper, get_preset, require_positive,
                               study_damper_mass)
from reduced.sweep import LOSS_OUTCOMES, critical_of, end_of, loss_length

from .builder import EXIT_SHAPES, GuideSettings, ModelSettings
from .engine import MujocoEngine
from .report import write_report

__all__ = ["CrosscheckConfig", "run_crosscheck", "common_start", "write_report", "error_budget",
           "best_fit_delta_mass", "member_dist", "orbit_widths", "step_widths", "width_summary", "whole_exit_row",
           "PERTURBATION"]

#: Tip offset between ensemble members [m]: rounding level for a 0.4 m rod (a few ulp of its coordinates
#: times 1e6); enough to decorrelate the chain's quasi-periodic motion within seconds, far too small to
#: change anything physical.
PERTURBATION = 1e-9

#: Periods the reduced model settles at each frequency of its own continuation when no fresh orbit exists.
CONTINUATION_SETTLE_PERIODS = 400

#: The chain's numerics at which its light-rod upper edge counts as converged to 0.1 Hz, two protocol
#: steps (benchmarks/bench_edge_convergence.txt, medians over 2-4 members): the exit's ds 10 -> 5 -> 2.5 mm
#: gives 2.825 -> 2.95 -> 2.925 Hz at h = 1e-4 s; h 1e-4 -> 5e-5 s at 5 mm gives 2.95 -> 3.025 Hz; the
#: contact time constant 2e-4 -> 1e-4 s at h = 5e-5 s gives 3.025 -> 3.10 Hz. The lower edge's medians
#: are 1.25 Hz at every numerics measured (benchmarks/bench_lower_edge.txt). So: ds = 5 mm at the exit
#: (the grid's 10 mm halved over the band), h = 5e-5 s, the guide's default contact.
CONVERGED_TIMESTEP = 5e-5
#: External lengths [m] whose rod is cut finer where it passes the exit: from below the light rod's
#: shortest sustained ell near its upper edge to above its longest near the lower edge.
CONVERGED_FINE_BAND = (0.28, 0.75)

#: Lowest frequency [Hz] of the Neimark-Sacker scans of the reduced model with a measured exit: below the chain's
#: own crossing (2.25-2.5 Hz at the converged numerics), where the pulled drag puts the model's (2.3-2.9 Hz).
NS_SCAN_START = 2.0

#: External length [m] at which ``CrosscheckConfig.pull_loads`` are given (the 2.5 Hz orbit's mean ell).
PULL_REFERENCE_ELL = 0.44

#: Seconds the exit-force fit leaves out at the start of its run (the start's transient) [s].
EXIT_FIT_SKIP = 2.0
#: Samples per period of the exit-force runs: the fit differentiates the tip velocity (~100 or more needed).
EXIT_FIT_SAMPLES = 400


@dataclass(frozen=True)
class CrosscheckConfig:
    """What the cross-check runs (SI units). ``quick()`` is the 4-minute version.

    Parameters
    ----------
    light_tip_mass, light_rod_mass : float
        m_L and gamma L of the light rod [kg].
    real_system : str
        Preset of the real rod (m_L, gamma L) [-].
    real_tip_mass, real_rod_mass : float, optional
        Overrides of the preset's m_L and gamma L [kg].
    u_amp : float
        bar u_g [m].
    height_freqs, real_freqs : tuple of float
        Frequencies of the height rows [Hz] for the light and the real rod.
    height_seconds : float
        Length of each height run [s]; statistics over the last ``average_periods`` periods.
    protocol_freq, freq_step, step_seconds, hold_seconds, freq_up_stop, freq_down_stop : float
        Protocol (ii): start [Hz], step [Hz], seconds per step, initial hold [s], limits [Hz].
    ensemble : int
        MuJoCo members per protocol (starts perturbed by k * PERTURBATION).
    ensemble_over : {'start', 'hinge-phase'}
        What the light rod's MuJoCo protocol members differ in: the start (k * PERTURBATION, default) or
        the chain's hinge phase (member k's hinges shifted k / ensemble of the exit's cell,
        :func:`reduced.ensemble.members`), from the unperturbed orbit.
    reduced_ensemble : int
        Reduced members per protocol (the reduced model's edges do not move with rounding-level
        perturbations; one member shows it, more cost little).
    n_segments, timestep : int, float
        The chain's numerics: N, segments of the grid over the rod length L (ds = L / N), and h [s].
    fine_band, fine_factor : (float, float) or None, int
        The graded chain's band of external lengths (ell_lo, ell_hi) [m] whose rod, where it passes the
        exit, is cut ``fine_factor`` times finer (:class:`mjsim.builder.ModelSettings`); None: uniform.
        The default band covers every ell the light and the real rod reach in the protocols (the
        light rod's lower edge at ~1.2 Hz is the highest), so the exit's ds is L / (N fine_factor)
        throughout.
    exit_shape : {'ellipsoid', 'capsule', 'mesh'}
        The guide's exit (:class:`mjsim.builder.GuideSettings`): box walls handing the rod to a bounded
        ellipsoidal flare (default), or each wall one capsule whose rounded top is the lip, which drags about a
        third as much and converges in ds but rises 0.6 m beside the free rod: the swinging rod touches it
        again up to 0.24 m above the exit and the light rod's orbit sits +3.6 % above the reduced model's
        (``benchmarks/bench_contact_drag.txt``, :mod:`mjsim.reach`). It is a different sleeve, a diagnostic.
        Or each wall one convex mesh whose flat side is the wall and whose top is the default's bounded flare:
        no hand-over, 0.4 of the default's drag, nothing touched above 50 mm.
    budget_ds : bool
        Include a run at 2N for the error budget.
    real_rod : bool
        Run the real-rod section.
    lumpings : tuple of str
        Reduced-model rules compared with the real rod.
    rule_damper : {'paper', 'rule'}
        The tip damper of those rules (``SystemParameters.damper_mass``). 'paper' (default): every rule's
        c = 2 zeta sqrt(3 m_c B / ell^3) has m_c = m_L + gamma L, the chain's damper (the chain runs the
        real rod under 'paper'), so the rules differ from the chain and from each other only in inertia
        and weight. 'rule': each rule's own lateral mass (m_L + 33/140 gamma ell for 'rayleigh' and
        'elastica', m_L for 'none'): about 17 % less damping ratio than the chain's at ell = 0.65 m, which
        alone moves their lower edges by 0.05-0.25 Hz (``benchmarks/bench_lower_edge_cause.txt``).
    audit_periods : int
        Periods of the chain's dissipation audit at each light-rod height frequency (0: none).
    detent_phases : int
        Hinge phases psi = 2 pi k / K over which the reduced model with the chain's cell detent
        (:mod:`reduced.detent`) runs the light rod's protocols (0: none).
    ringdown_freqs : tuple of float
        Frequencies [Hz] of the light rod's ringdowns in both engines (:func:`reduced.floquet.ringdown`: the
        stability of the sustained orbit, which sets the upper edge); empty: none.
    ringdown_seconds : float
        Length of each ringdown [s] (at least 92 periods).
    exit_fit_freq : float
        Frequency [Hz] of the run on which the exit force of each engine is fitted (:func:`exit_drag_edges`);
        0: none.
    exit_fit_seconds : float
        Length of that run [s] (the fit leaves out its first 2 s).
    pull_ells : tuple of float
        External lengths [m] at which the chain's sliding drag is measured by pulling the bent light rod
        through the guide (:func:`mjsim.pull.exit_pull_through`); empty: none.
    pull_loads : tuple of float
        Dead tip loads P [N] of those pulls at ell = PULL_REFERENCE_ELL, scaled as (PULL_REFERENCE_ELL / ell)^2
        at the other lengths (the elastica's theta_L depends on P ell^2 / B only, so every length sees the
        same tip rotations); at least two, the rows of the drag table (:class:`mjsim.pull.DragTable`). The
        default spans theta_L = 0.13-0.69 rad, what the orbit reaches between the edges.
    pull_speed : float
        Sliding speed of the pulls [m/s].
    pull_cells : int
        Width of each pull's window in cells of the exit's ds.
    pull_settle_seconds : float
        Time the bent rod settles under its load before each pull [s].
    quick : bool
        Marks a quick (not converged) run in the report.
    """

    light_tip_mass: float = 0.195
    light_rod_mass: float = 0.002
    real_system: str = "exp130"
    real_tip_mass: Optional[float] = None
    real_rod_mass: Optional[float] = None
    u_amp: float = 0.005
    zeta: float = 0.005
    height_freqs: tuple = (1.5, 2.0, 2.5, 3.0, 3.5)
    real_freqs: tuple = (2.3, 2.5, 2.7)
    height_seconds: float = 40.0
    average_periods: int = 60
    protocol_freq: float = 2.5
    freq_step: float = 0.05
    step_seconds: float = 15.0
    hold_seconds: float = 60.0
    freq_up_stop: float = 4.5
    freq_down_stop: float = 0.8
    ensemble: int = 4
    ensemble_over: str = "start"
    reduced_ensemble: int = 2
    n_segments: int = 80
    timestep: float = CONVERGED_TIMESTEP
    fine_band: Optional[tuple] = CONVERGED_FINE_BAND
    fine_factor: int = 2
    exit_shape: str = "ellipsoid"
    budget_ds: bool = True
    real_rod: bool = True
    real_edges: bool = True
    lumpings: tuple = ("paper", "rayleigh", "elastica", "none")
    rule_damper: str = "paper"
    mass_step: float = 0.010
    mass_settle_seconds: float = 5.0
    mass_drift_tol: float = 0.05
    detent_phases: int = 8
    audit_periods: int = 8
    ringdown_freqs: tuple = (2.25, 2.5)
    ringdown_seconds: float = 80.0
    exit_fit_freq: float = 2.25
    exit_fit_seconds: float = 30.0
    pull_ells: tuple = (0.44, 0.65)
    pull_loads: tuple = (2.0, 4.0, 7.0, 10.0, 13.0)
    pull_speed: float = 0.05
    pull_cells: int = 8
    pull_settle_seconds: float = 1.5
    quick: bool = False

    def __post_init__(self) -> None:
        require_positive(self, ("height_seconds", "freq_step", "step_seconds", "hold_seconds", "u_amp", "timestep",
                     "protocol_freq", "mass_settle_seconds", "mass_step"))
        if not (isinstance(self.ensemble, int) and 1 <= self.ensemble <= 256):
            raise ParameterError(f"ensemble = {self.ensemble!r} must be an integer in [1, 256]")
        if self.ensemble_over not in ENSEMBLE_KINDS:
            raise ParameterError(f"ensemble_over = {self.ensemble_over!r} must be one of {', '.join(ENSEMBLE_KINDS)}")
        if not (isinstance(self.reduced_ensemble, int) and 1 <= self.reduced_ensemble <= 256):
            raise ParameterError(f"reduced_ensemble = {self.reduced_ensemble!r} must be an integer in [1, 256]")
        if not (self.freq_down_stop < self.protocol_freq < self.freq_up_stop):
            raise ParameterError(f"freq_down_stop = {self.freq_down_stop} Hz < protocol_freq = {self.protocol_freq}"
                                 f" Hz < freq_up_stop = {self.freq_up_stop} Hz must hold")
        if not self.height_freqs:
            raise ParameterError("height_freqs must name at least one frequency [Hz]")
        check_rule_damper(self.rule_damper)
        if self.exit_shape not in EXIT_SHAPES:
            raise ParameterError(f"exit_shape = {self.exit_shape!r} must be one of {', '.join(EXIT_SHAPES)}")
        for f in tuple(self.height_freqs) + tuple(self.real_freqs) + tuple(self.ringdown_freqs):
            if not (math.isfinite(f) and 0.1 <= f <= 100):
                raise ParameterError(f"frequency {f!r} Hz is outside [0.1, 100] Hz")
        if not (self.exit_fit_freq == 0 or (math.isfinite(self.exit_fit_freq) and 0.1 <= self.exit_fit_freq <= 100)):
            raise ParameterError(f"exit_fit_freq = {self.exit_fit_freq!r} Hz must be 0 (none) or lie in [0.1, 100] Hz")
        if self.exit_fit_freq and not (math.isfinite(self.exit_fit_seconds)
                                       and self.exit_fit_seconds - EXIT_FIT_SKIP >= 4.0 / self.exit_fit_freq):
            raise ParameterError(f"exit_fit_seconds = {self.exit_fit_seconds!r} s must exceed the fit's skipped "
                                 f"{EXIT_FIT_SKIP} s by at least 4 periods at {self.exit_fit_freq} Hz")
        if self.pull_ells:
            L = self.light_params().rod_length
            if not all(math.isfinite(e) and 0.2 <= e <= L - 0.15 for e in self.pull_ells):
                raise ParameterError(f"pull_ells = {self.pull_ells!r} m must lie in [0.2, {L - 0.15:.3f}] m")
            if not (len(self.pull_loads) >= 2 and all(math.isfinite(P) and 0.0 < P <= 20.0 for P in self.pull_loads)):
                raise ParameterError(f"pull_loads = {self.pull_loads!r} N must name at least two loads in (0, 20] N")
            if len(self.pull_ells) > DRAG_ROWS_MAX or len(self.pull_loads) > DRAG_POINTS_MAX:
                raise ParameterError(f"pull_ells = {self.pull_ells!r} m and pull_loads = {self.pull_loads!r} N: at "
                                     f"most {DRAG_ROWS_MAX} lengths and {DRAG_POINTS_MAX} loads (the drag table's "
                                     "rows and points)")
            if not (math.isfinite(self.pull_speed) and 0.0 < self.pull_speed <= 1.0):
                raise ParameterError(f"pull_speed = {self.pull_speed!r} m/s must lie in (0, 1] m/s")
            if not (isinstance(self.pull_cells, int) and 1 <= self.pull_cells <= 64):
                raise ParameterError(f"pull_cells = {self.pull_cells!r} must be an integer in [1, 64]")
            if not (math.isfinite(self.pull_settle_seconds) and 0.0 < self.pull_settle_seconds <= 60.0):
                raise ParameterError(f"pull_settle_seconds = {self.pull_settle_seconds!r} s must lie in (0, 60] s")
        self.model_settings()          # the chain's numerics (N, h, band) checked where they are set
        for f in self.ringdown_freqs:
            if not self.ringdown_seconds * f >= 92:
                raise ParameterError(f"ringdown_seconds = {self.ringdown_seconds!r} s must cover at least 92 periods "
                                     f"at {f} Hz (the two-mode fit)")

    @classmethod
    def quick_config(cls, **over) -> "CrosscheckConfig":
        """Fewer frequencies, 8 s runs, protocol steps of 0.1 Hz every 4 s after an 8 s hold, 2 members, the
        real rod's height at 2.5 Hz only, at the coarse numerics (uniform N = 80, h = 1e-4 s): about 210
        simulated seconds of the chain. Its thresholds are not converged."""
        base = dict(n_segments=80, timestep=1e-4, fine_band=None,
                    height_freqs=(2.0, 2.5, 3.0), real_freqs=(2.5,), height_seconds=8.0, average_periods=16,
                    freq_step=0.1, step_seconds=4.0, hold_seconds=8.0, ensemble=2, reduced_ensemble=1,
                    budget_ds=False, real_edges=False, lumpings=("paper", "rayleigh", "elastica", "none"),
                    mass_settle_seconds=4.0, detent_phases=4, audit_periods=0, ringdown_freqs=(), pull_ells=(0.44,),
                    pull_cells=2, quick=True)
        base.update(over)
        return cls(**base)

    def light_params(self) -> SystemParameters:
        return get_preset("B", tip_mass=self.light_tip_mass, rod_mass=self.light_rod_mass, u_amp=self.u_amp,
                          zeta=self.zeta, freq=self.protocol_freq)

    def real_params(self, lumping="paper") -> SystemParameters:
        over = {k: v for k, v in (("tip_mass", self.real_tip_mass), ("rod_mass", self.real_rod_mass)) if v is not None}
        return get_preset(self.real_system, u_amp=self.u_amp, zeta=self.zeta, freq=self.protocol_freq,
                          lumping=lumping, damper_mass=study_damper_mass(lumping, self.rule_damper), **over)

    def model_settings(self, n_segments: Optional[int] = None) -> ModelSettings:
        """The chain's model settings (grid N, h, the graded band); ``n_segments`` overrides N."""
        return ModelSettings(n_segments=n_segments or self.n_segments, timestep=self.timestep,
                             fine_band=self.fine_band, fine_factor=self.fine_factor,
                             guide=GuideSettings(exit_shape=self.exit_shape))

    def custom_settings(self) -> bool:
        """Whether the chain needs its ModelSettings spelled out (a graded band or a non-default exit) rather
        than derived from N and h, as the stores of uniform runs record them."""
        return self.fine_band is not None or self.exit_shape != EXIT_SHAPES[0]

    def mujoco(self, n_segments: Optional[int] = None, samples_per_period: int = 100) -> MujocoEngine:
        st = self.model_settings(n_segments)
        # a uniform chain's engine as the stores of uniform runs record it (settings derived from N and h)
        return MujocoEngine(n_segments=st.n_segments, timestep=st.timestep, samples_per_period=samples_per_period,
                            settings=st if self.custom_settings() else None)

    def exit_ds(self) -> float:
        """The chain's segment length where the rod passes the exit [m] (the band's, for a graded chain)."""
        ds = self.light_params().rod_length / self.n_segments
        return ds / self.fine_factor if self.fine_band is not None else ds

    def numerics(self) -> str:
        """The chain's numerics in words."""
        L = self.light_params().rod_length
        exit_words = "" if self.exit_shape == EXIT_SHAPES[0] else f", {self.exit_shape} exit"
        if self.fine_band is None:
            return (f"N = {self.n_segments} (ds = {L / self.n_segments * 1e3:.1f} mm), h = {self.timestep:g} s"
                    + exit_words)
        lo, hi = self.fine_band
        exit_mm = f"{self.exit_ds() * 1e3:.2f}"
        exit_mm = exit_mm[:-1] if exit_mm.endswith("0") else exit_mm    # 5.0, 2.5, 1.25
        return (f"graded chain: ds = {exit_mm} mm where the rod passes the exit while "
                f"{lo:g} m < ℓ < {hi:g} m, {L / self.n_segments * 1e3:.1f} mm elsewhere (grid N = "
                f"{self.n_segments}), h = {self.timestep:g} s" + exit_words)

    def flare(self) -> Optional[Flare]:
        """The chain's guide flare as the reduced model's :class:`~reduced.flare.Flare` (None for a sharp exit).
        The capsule exit's lip, a circle of radius R_f, is the flare ellipse of the same vertex radius and the
        height c = min(R_f, 0.5 m): their offsets from the wall differ by (z^2 / 4)(1/c^2 - 1/R_f^2) of
        themselves, under 2 % up to the 0.24 m at which the chain's rod touches the lip on its 2 Hz orbit
        (:mod:`mjsim.reach`; the reduced model's wrap reaches 0.19 m there). With it the reduced model leaves
        +0.46 % of the chain's +3.38 % height bias at 2 Hz, beside the default exit's +0.35 % with its own
        flare (``benchmarks/bench_contact_drag.txt`` section 6)."""
        g = self.mujoco().model_settings().guide
        if g.flare_radius <= 0:
            return None
        if g.exit_shape == "capsule":
            return Flare(g.flare_radius, min(g.flare_radius, 0.5))
        return Flare(g.flare_radius, g.flare_height)

    def pull_load(self, ell: float, load: float) -> float:
        """The pull's tip load at ``ell`` for the load ``load`` given at PULL_REFERENCE_ELL [N]."""
        return round(load * (PULL_REFERENCE_ELL / ell) ** 2, 6)

    def protocol_kw(self, direction: str) -> dict:
        stop = self.freq_up_stop if direction == "up" else self.freq_down_stop
        return dict(freq_stop=stop, freq_step=self.freq_step, step_seconds=self.step_seconds,
                    hold_seconds=self.hold_seconds)

    def to_dict(self) -> dict:
        """The fields; ``ensemble_over`` only where it is not 'start', so that the tasks of a start ensemble
        (whose kwargs hold the config) keep their store fingerprints."""
        d = dataclasses.asdict(self)
        if self.ensemble_over == "start":
            d.pop("ensemble_over")
        # the exit fit's fields where they are at their defaults, for the same reason
        for name in ("exit_fit_freq", "exit_fit_seconds"):
            if d[name] == _FIELD_DEFAULTS[name]:
                d.pop(name)
        # the default exit's record as before the exit could be chosen
        if self.exit_shape == EXIT_SHAPES[0]:
            d.pop("exit_shape")
        # a uniform chain's record as before the graded band existed
        if self.fine_band is None:
            d.pop("fine_band")
            d.pop("fine_factor")
        # the tasks that hold the config run the chain, which the rules' damper does not touch; the rules'
        # tasks carry it in their params (``record`` keeps it for the report)
        d.pop("rule_damper")
        # nor the pulls, whose tasks carry their own arguments
        for name in PULL_FIELDS:
            d.pop(name)
        return d

    def record(self) -> dict:
        """The fields as the report's ``crosscheck.json`` states them: :meth:`to_dict`, the rules' damper and the
        pulls."""
        return {**self.to_dict(), "rule_damper": self.rule_damper, **{n: getattr(self, n) for n in PULL_FIELDS}}


_FIELD_DEFAULTS = {f.name: f.default for f in dataclasses.fields(CrosscheckConfig)}
#: the pull-through's fields (left out of the record that task fingerprints hold)
PULL_FIELDS = ("pull_ells", "pull_loads", "pull_speed", "pull_cells", "pull_settle_seconds")


# ---------------------------------------------------------------------------------------------------
# starts shared by both engines
# ---------------------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=64)
def common_start(params: SystemParameters, freq: float, via_freq: float, step: float = 0.05):
    """A reduced-model state at ``freq`` that both engines start from, and how it was reached.

    The settled orbit (:class:`~reduced.engine.OrbitStart`) where the reduced model has one from its
    counter-phase start; otherwise its own continuation from ``via_freq`` in steps of ``step`` [Hz]
    (:data:`CONTINUATION_SETTLE_PERIODS` each), then a quarter period more, so the chain starts near
    straight as with the orbit. Returns (EngineState or None, description); memoized, since the
    tasks, the error budget and the report all ask for the same starts.
    """
    from reduced.sweep import frequency_grid, sweep

    eng = ReducedEngine()
    p = params.replace(freq=freq)
    ini, _ = orbit_tip_state(p, OrbitStart())
    if ini is not None:
        return (EngineState("reduced", ini.phase / p.omega, ini.phase, ini.x, ini.y, ini.vx, ini.vy, p,
                            origin={"start": "orbit"}), "reduced orbit (2000 periods from counter-phase)")
    grid = frequency_grid(via_freq, freq, step)
    sw = sweep(params, grid, settle_periods=CONTINUATION_SETTLE_PERIODS, initial=OrbitStart(), progress=False,
               engine=eng)
    if sw.points[-1].outcome != "sustained" or abs(sw.points[-1].freq - freq) > 1e-9:
        return None, f"no reduced orbit at {freq} Hz, fresh or by continuation from {via_freq} Hz"
    res = eng.run(p, 0.25 * p.period, sw.final_states[-1])
    st = dataclasses.replace(res.final_state, origin={"start": "reduced continuation", "via_freq": via_freq})
    return st, f"reduced continuation from {via_freq} Hz ({step} Hz steps, {CONTINUATION_SETTLE_PERIODS} periods)"


def audit_task(params: SystemParameters, periods: int, n_segments: int = 80, timestep: float = 1e-4,
               settings: Optional[ModelSettings] = None) -> dict:
    """The chain's dissipation audit (:func:`mjsim.energy.dissipation_audit`) at ``params.freq``; ``settings``
    (a graded chain) replaces ``n_segments`` and ``timestep``."""
    from .energy import dissipation_audit
    try:
        return {"row": dissipation_audit(params, periods, n_segments=n_segments, timestep=timestep,
                                         settings=settings).to_dict()}
    except ValueError as e:
        return {"row": {"freq": params.freq, "error": str(e)}}


def continuation_task(params: SystemParameters, engine: MujocoEngine, start: MassContinuationStart) -> dict:
    """Mass continuation to ``params`` (fills the start cache); row: success, final ell, steps taken."""
    from .engine import MassContinuationFailed, mass_continuation
    try:
        state, path, cache = mass_continuation(params, engine, start)
    except MassContinuationFailed as e:
        return {"row": {"ok": False, "reason": str(e), "steps": len(e.path)}, "path": e.path}
    ok_steps = [s for s in path if s["ok"]]
    return {"row": {"ok": True, "reason": "reached", "steps": len(path),
                    "retries": sum(not s["ok"] for s in path),
                    "ell_mean_last_step": ok_steps[-1]["ell_mean"] if ok_steps else None},
            "path": path, "cache": cache}


# ---------------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------------

def pull_task(params: SystemParameters, settings: ModelSettings, ell: float, tip_force: float, speed: float,
              cells: int, settle_time: float, profile: bool = False) -> dict:
    """The chain's sliding drag at ``ell`` under the tip load ``tip_force`` (:func:`mjsim.pull.exit_pull_through`)."""
    from .pull import exit_pull_through
    return exit_pull_through(params, settings, ell, tip_force, speed, cells=cells, settle_time=settle_time,
                             profile=profile).to_dict()


def pulled_drags(cfg: CrosscheckConfig, outcomes: dict) -> dict:
    """{ell: {'points': [(theta_L [rad], drag [N s/m]), ...], 'errors': [the drags' standard errors [N s/m]
    (None in a pull stored without it)]}} from the stored pulls, the lengths with two loads or more (a row of
    :class:`mjsim.pull.DragTable` each)."""
    out = {}
    for ell in cfg.pull_ells:
        pts, errs = [], []
        for load in cfg.pull_loads:
            o = outcomes.get(f"light-pull-mujoco-{ell:.3f}-{cfg.pull_load(ell, load):g}")
            if o is not None and o.status == "done":
                pts.append((o.value["theta_tip"], o.value["drag"]))
                e = o.value.get("drag_error")
                errs.append(float(e) if e is not None and math.isfinite(e) else None)
        if len(pts) >= 2:
            out[ell] = {"points": [list(map(float, q)) for q in pts], "errors": errs}
    return out


def _fkey(f: float) -> str:
    return f"{f:.2f}"


def light_tasks(cfg: CrosscheckConfig) -> tuple[list, dict]:
    """Tasks of the light-rod section, and the shared starts' descriptions."""
    p = cfg.light_params()
    red, mj = ReducedEngine(), cfg.mujoco()
    tasks, starts = [], {}
    for f in cfg.height_freqs:
        st, how = common_start(p, f, cfg.protocol_freq)
        starts[_fkey(f)] = how
        if st is None:
            continue
        for eng in (red, mj):
            tasks.append(Task(f"light-height-{eng.name}-{_fkey(f)}", "reduced.tasks:height",
                              dict(engine=eng, params=p.replace(freq=f), start=st, duration=cfg.height_seconds,
                                   average_periods=cfg.average_periods, label="light")))
    if cfg.audit_periods:
        for f in cfg.height_freqs:
            if starts.get(_fkey(f), "").startswith("reduced orbit"):
                tasks.append(Task(f"light-audit-mujoco-{_fkey(f)}", "mjsim.crosscheck:audit_task",
                                  dict(params=p.replace(freq=f), periods=cfg.audit_periods,
                                       **({"settings": cfg.model_settings()} if cfg.custom_settings()
                                          else {"n_segments": cfg.n_segments, "timestep": cfg.timestep}))))
    if cfg.budget_ds:
        f = cfg.protocol_freq
        st, _ = common_start(p, f, cfg.protocol_freq)
        n2 = 2 * cfg.n_segments
        tasks.append(Task(f"light-height-mujoco-N{n2}-{_fkey(f)}", "reduced.tasks:height",
                          dict(engine=cfg.mujoco(n2), params=p.replace(freq=f), start=st,
                               duration=cfg.height_seconds, average_periods=cfg.average_periods,
                               label=f"light N={n2}")))
    for f in cfg.ringdown_freqs:
        for eng in (red, mj):
            tasks.append(Task(f"light-ringdown-{eng.name}-{_fkey(f)}", "reduced.tasks:ringdown",
                              dict(engine=eng, params=p.replace(freq=f), duration=cfg.ringdown_seconds,
                                   label="light")))
    if cfg.exit_fit_freq:
        f, fl = cfg.exit_fit_freq, cfg.flare()
        ds = cfg.exit_ds()
        # the chain, and the reduced model with the same flare as the fit's null control
        for eng in (ReducedEngine(steps_per_period=EXIT_FIT_SAMPLES, samples_per_period=EXIT_FIT_SAMPLES, flare=fl),
                    cfg.mujoco(samples_per_period=EXIT_FIT_SAMPLES)):
            tasks.append(Task(f"light-exit-{eng.name}-{_fkey(f)}", "reduced.tasks:exit_force",
                              dict(engine=eng, params=p.replace(freq=f), duration=cfg.exit_fit_seconds, ds=ds,
                                   flare=fl, skip=EXIT_FIT_SKIP, label="light")))
    for ell in cfg.pull_ells:
        for load in cfg.pull_loads:
            P = cfg.pull_load(ell, load)
            tasks.append(Task(f"light-pull-mujoco-{ell:.3f}-{P:g}", "mjsim.crosscheck:pull_task",
                              dict(params=p, settings=cfg.model_settings(), ell=ell, tip_force=P, speed=cfg.pull_speed,
                                   cells=cfg.pull_cells, settle_time=cfg.pull_settle_seconds)))
    for direction in ("up", "down"):
        for eng, k_max, over in ((red, cfg.reduced_ensemble, "start"), (mj, cfg.ensemble, cfg.ensemble_over)):
            for k, (e, s) in enumerate(members(eng, OrbitStart(), k_max, over, PERTURBATION)):
                key = f"light-{direction}-{eng.name}-" + ("k" if over == "start" else "s") + str(k)
                tasks.append(Task(key, "reduced.tasks:protocol",
                                  dict(engine=e, params=p, kind="frequency", start=s, label=f"light {direction}",
                                       **cfg.protocol_kw(direction))))
        # the reduced model with the chain's measured cell detent (reduced.detent), over the hinge phase psi
        for k in range(cfg.detent_phases):
            det = ReducedEngine(detent=Detent.for_chain(cfg.exit_ds(),
                                                        psi=2 * math.pi * k / cfg.detent_phases))
            tasks.append(Task(f"light-{direction}-reduced_detent-k{k}", "reduced.tasks:protocol",
                              dict(engine=det, params=p, kind="frequency", start=OrbitStart(),
                                   label=f"light {direction} detent", **cfg.protocol_kw(direction))))
    return tasks, starts


def _mass_start(cfg: CrosscheckConfig, k: int) -> MassContinuationStart:
    return MassContinuationStart(mass_step=cfg.mass_step, settle_seconds=cfg.mass_settle_seconds,
                                 tip_offset=k * PERTURBATION, drift_tol=cfg.mass_drift_tol)


def real_tasks(cfg: CrosscheckConfig) -> tuple[list, list]:
    """(continuation tasks, tasks that start from their cached states or from reduced orbits)."""
    mj, red = cfg.mujoco(), ReducedEngine()
    pm = cfg.real_params("paper")
    first = [Task(f"real-continuation-mujoco-k{k}", "mjsim.crosscheck:continuation_task",
                  dict(params=pm, engine=mj, start=_mass_start(cfg, k))) for k in range(cfg.ensemble)]
    second = []
    for f in cfg.real_freqs:
        second.append(Task(f"real-height-mujoco-{_fkey(f)}", "mjsim.crosscheck:real_height_task",
                           dict(cfg=cfg, freq=f, k=0)))
        for rule in cfg.lumpings:
            second.append(Task(f"real-height-reduced-{rule}-{_fkey(f)}", "reduced.tasks:height",
                               dict(engine=red, params=cfg.real_params(rule).replace(freq=f), start=OrbitStart(),
                                    duration=cfg.height_seconds, average_periods=cfg.average_periods,
                                    label=f"real {rule}")))
    if cfg.real_edges:
        for direction in ("up", "down"):
            for k in range(cfg.ensemble):
                second.append(Task(f"real-{direction}-mujoco-k{k}", "mjsim.crosscheck:real_protocol_task",
                                   dict(cfg=cfg, direction=direction, k=k)))
            for rule in cfg.lumpings:
                second.append(Task(f"real-{direction}-reduced-{rule}", "reduced.tasks:protocol",
                                   dict(engine=red, params=cfg.real_params(rule), kind="frequency", start=OrbitStart(),
                                        label=f"real {direction} {rule}", **cfg.protocol_kw(direction))))
    return first, second


def real_height_task(cfg: CrosscheckConfig, freq: float, k: int = 0) -> dict:
    """Real-rod height at ``freq`` from member k's mass-continuation state at ``protocol_freq``."""
    from reduced.tasks import height
    from .engine import mass_continuation
    state, _, _ = mass_continuation(cfg.real_params("paper"), cfg.mujoco(), _mass_start(cfg, k))
    return height(cfg.mujoco(), cfg.real_params("paper").replace(freq=freq), state, cfg.height_seconds,
                  cfg.average_periods, label="real")


def real_protocol_task(cfg: CrosscheckConfig, direction: str, k: int) -> dict:
    """Protocol (ii) on the real rod from member k's mass-continuation state."""
    from reduced.tasks import protocol
    from .engine import mass_continuation
    state, _, _ = mass_continuation(cfg.real_params("paper"), cfg.mujoco(), _mass_start(cfg, k))
    return protocol(cfg.mujoco(), cfg.real_params("paper"), "frequency", state, label=f"real {direction}",
                    **cfg.protocol_kw(direction))


def run_crosscheck(cfg: CrosscheckConfig, out_dir, *, jobs: Optional[int] = None, scheduler: Optional[str] = None,
                   progress: bool = False, report_only: bool = False) -> dict:
    """Run (or resume) the cross-check into ``out_dir`` and write its report; returns ``crosscheck.json``.

    ``report_only``: run nothing; write the report from the tasks the store already holds (a study in
    progress or interrupted), listing the ones still missing."""
    out = Path(out_dir)
    tasks, starts = light_tasks(cfg)
    manifest = {"study": "crosscheck", "config": cfg.record()}
    if report_only:
        from reduced.execution import read_store
        every = tasks + (sum(real_tasks(cfg), []) if cfg.real_rod else [])
        outcomes = read_store(out, [t.key for t in every])
        summary = write_report(cfg, out, outcomes, starts, missing=[t.key for t in every if t.key not in outcomes])
        summary["execution"] = []
        write_json(out / "crosscheck.json", summary)
        return summary
    runs = []
    if cfg.real_rod:
        first, second = real_tasks(cfg)
        runs.append(run_tasks(tasks + first, out, jobs=jobs, scheduler=scheduler, progress=progress,
                              manifest=manifest, desc="crosscheck (1/2)"))
        runs.append(run_tasks(tasks + first + second, out, jobs=jobs, scheduler=scheduler, progress=progress,
                              manifest=manifest, desc="crosscheck (2/2)"))
    else:
        runs.append(run_tasks(tasks, out, jobs=jobs, scheduler=scheduler, progress=progress, manifest=manifest,
                              desc="crosscheck"))
    final = runs[-1]
    summary = write_report(cfg, out, {o.key: o for o in final.outcomes}, starts)
    summary["execution"] = [r.summary() for r in runs]
    write_json(out / "crosscheck.json", summary)
    return summary


# ---------------------------------------------------------------------------------------------------
# analysis
# ---------------------------------------------------------------------------------------------------

#: the member part of a task key: k<j> (perturbed start) or s<j> (hinge phase j / K)
_MEMBER = re.compile(r"[ks]\d+")


def _protocol_runs(outcomes: dict, prefix: str):
    """(direction, engine/rule, value) of each finished protocol task whose key starts with ``prefix``:
    keys such as up-mujoco-k0, up-mujoco-s1 (hinge phase), down-reduced-paper, with the member part dropped."""
    for key, o in outcomes.items():
        if not key.startswith(prefix) or o.status != "done" or "steps" not in (o.value or {}):
            continue
        parts = key[len(prefix):].split("-")
        yield parts[0], "-".join(p for p in parts[1:] if not _MEMBER.fullmatch(p)), o.value


def loss_lengths(outcomes: dict, prefix: str) -> dict:
    """{'down': {engine/rule: distribution of the ell reached before the loss [m]}}: the longest step mean
    over a protocol-down run's sustained steps. Going down ell grows as f falls and a collapse (injection)
    only lowers a step's mean, so the longest mean is the last settled length. Going up the same collapse
    would be the shortest mean, so the up direction has no such measure here. Where an edge is a length
    rather than a frequency, this is what the engines share or not."""
    out: dict = {}
    for direction, who, value in _protocol_runs(outcomes, prefix):
        ell = loss_length(value["steps"])
        if direction == "down" and ell is not None and value["row"].get("freq_critical") is not None:
            out.setdefault(direction, {}).setdefault(who, []).append(ell)
    return {d: {w: distribution(v) for w, v in ws.items()} for d, ws in out.items()}


def edge_shifts(edges_light: dict, edges_real: dict) -> dict:
    """{direction: {who: shift}} of the real rod's edges from the light rod's [Hz], each engine against
    itself: the chain's member medians (and the widest min-max difference), each rule's real-rod edge
    minus the reduced model's light-rod edge. The light rod (B) carries nearly the real rod's total mass
    at its tip, so a shift is what distributing the rod's mass does to the edge, with the engines' common
    difference cancelled. An engine or rule without an edge on either side has no entry."""
    out: dict = {}
    for direction in ("down", "up"):
        light, real = edges_light.get(direction, {}), edges_real.get(direction, {})
        row = {}
        a, b = real.get("mujoco"), light.get("mujoco")
        if a and b and a["median"] is not None and b["median"] is not None:
            row["mujoco"] = {"shift": a["median"] - b["median"], "min": a["min"] - b["max"], "max": a["max"] - b["min"]}
        ref = light.get("reduced")
        for who, d in real.items():
            if who.startswith("reduced-") and ref and ref["median"] is not None and d["median"] is not None:
                row[who] = {"shift": d["median"] - ref["median"]}
        if row:
            out[direction] = row
    return out


def _edges(outcomes: dict, prefix: str) -> dict:
    """{direction: {engine/rule: distribution of f_cr}} from protocol tasks whose keys start with prefix."""
    out: dict = {}
    for direction, who, value in _protocol_runs(outcomes, prefix):
        out.setdefault(direction, {}).setdefault(who, []).append(value["row"])

    return {d: {w: member_dist(v) for w, v in ws.items()} for d, ws in out.items()}


def member_dist(rows: list) -> dict:
    """The f_cr distribution of protocol members' rows: only a lost rod has an f_cr; a member still sustained
    at the protocol's last frequency is censored (the edge lies beyond), one that diverged (a numerical
    failure) is counted apart with where it failed."""
    return {**distribution([critical_of(r) for r in rows]),
            "censored": sum(r.get("outcome") == "sustained" for r in rows),
            "diverged": [end_of(r) for r in rows if r.get("outcome") == "diverged"]}


def stability(cfg: CrosscheckConfig, outcomes: dict) -> dict:
    """The reduced model's Neimark-Sacker frequency along protocol (ii) upward (:mod:`reduced.floquet`) and
    the ringdown rows of both engines (fitted modulation and axial pairs beside the reduced multipliers)."""
    from reduced.floquet import floquet_scan, neimark_sacker
    from reduced.sweep import frequency_grid

    step = max(cfg.freq_step, 0.05)
    scan = floquet_scan(cfg.light_params(), frequency_grid(cfg.protocol_freq, cfg.freq_up_stop, step))
    rows = sorted((o.value["row"] for k, o in outcomes.items()
                   if k.startswith("light-ringdown-") and o.status == "done"), key=lambda r: (r["freq"], r["engine"]))
    return {"neimark_sacker_reduced": neimark_sacker(scan), "scan_step": step,
            "modulation_modulus_reduced": {_fkey(r.freq): r.modulation()[0] for r in scan}, "ringdowns": rows}


def branch_ends(cfg: CrosscheckConfig) -> dict:
    """{'light': {'reduced': row}, 'real': {'reduced-<rule>': row}}: where the reduced model's periodic orbit
    ends going down from ``protocol_freq`` (:func:`reduced.floquet.orbit_fold`: its last frequency, 'fold'
    or 'rod end', the last orbit's mean and largest ell) and the damped harmonic balance's fold
    (:func:`reduced.asymptotics.damped_fold_for`). The protocol's lower edge lies above the branch's end
    where its steps are larger than the orbits' basins survive (:mod:`reduced.passage`); the end is the
    protocol-free threshold.
    A row holds ``error`` where no orbit could be followed."""
    from reduced.asymptotics import damped_fold_for
    from reduced.floquet import orbit_fold

    systems = [("light", "reduced", cfg.light_params())]
    if cfg.real_rod:
        systems += [("real", f"reduced-{rule}", cfg.real_params(rule)) for rule in cfg.lumpings]
    out: dict = {}
    for rod, who, p in systems:
        row: dict = {}
        try:
            e = orbit_fold(p, cfg.freq_down_stop)
            row.update(freq=e.freq, resolution=e.resolution, end=e.end, ell_mean=e.ell_mean, ell_max=e.ell_max)
        except ParameterError as err:
            row["error"] = str(err)
        try:
            hb = damped_fold_for(p)
            row.update(hb_freq=hb.freq, hb_ell=hb.ell)
        except ValueError as err:
            row["hb_error"] = str(err)
        out.setdefault(rod, {})[who] = row
    return out


def best_fit_delta_mass(cfg: CrosscheckConfig, freq: float, ell_target: float, tol: float = 1e-6):
    """The uniform Delta m [kg] with which the reduced model's ell_mean matches ``ell_target`` [m] at
    ``freq`` (:func:`reduced.fit.best_fit_delta_mass` on [0, m_L + 2 gamma L], runs as long as the
    cross-check's height runs); None when the target lies outside what that range gives."""
    from reduced.fit import best_fit_delta_mass as fit
    # the uniform-Delta-m tip model with its own damper (m_c = m_L + Delta m), as the lumping study fits it
    return fit(cfg.real_params().replace(freq=freq, damper_mass="rule"), ell_target, duration=cfg.height_seconds,
               average_periods=cfg.average_periods, tol=tol)


def damping_corrected_edges(cfg: CrosscheckConfig, outcomes: dict) -> Optional[dict]:
    """The reduced model's protocol-(ii) edges with zeta + zeta_extra, zeta_extra the chain's measured
    extra dissipation (audit) at the lowest audited frequency, where the lower edge lies; None without
    audits."""
    from reduced.tasks import protocol
    audits = sorted((o.value["row"] for k, o in outcomes.items()
                     if k.startswith("light-audit") and o.status == "done" and "zeta_extra" in o.value["row"]),
                    key=lambda r: r["freq"])
    if not audits:
        return None
    a = audits[0]
    p = cfg.light_params().replace(zeta=cfg.zeta + a["zeta_extra"])
    out = {"zeta_extra": a["zeta_extra"], "audit_freq": a["freq"]}
    for direction in ("up", "down"):
        out[direction] = protocol(ReducedEngine(), p, "frequency", OrbitStart(), **cfg.protocol_kw(direction))["row"]["freq_critical"]
    return out


def exit_drag_edges(cfg: CrosscheckConfig, outcomes: dict) -> Optional[dict]:
    """The light rod's edges in the reduced model with the exit each engine's own run measures.

    Each engine's exit-force fit (task ``light-exit-<engine>-<f>``, :func:`reduced.detent.fit_exit_force`
    against the reduced model with the flare) becomes a :class:`~reduced.detent.Detent`; the reduced model
    with the flare and that exit runs protocol (ii) up and down from the same orbit as the cross-check's
    reduced members, and its modulation pair is followed up from ``exit_fit_freq`` (Neimark-Sacker point).
    Models: the flare alone (the reference), the chain's fitted drag alone, its fitted drag with the fitted
    cell ripple (the reduced model's own fit, the null control, is reported but adds no rows), and the sliding
    drag measured by pulling the bent rod through the chain's guide (:func:`pulled_drags`; no orbit in it) as
    a table in theta_L (:class:`mjsim.pull.DragTable`): each of ``pull_ells``' row alone (held at every ell),
    and, with two lengths or more, all rows (linear in ell between them); and, where the chain's fit and pulls
    are both stored, the whole exit (:func:`whole_exit_row`: the table of every pulled length, the fitted ripple
    and the fit's residual below RESIDUAL_BELOW as tones, an ensemble of ``detent_phases`` members), and the
    whole exit again with the fit's own drag instead of the pulled one (a pull under a dead tip load measures
    about twice the dissipation the chain's contacts have on the orbit, ``benchmarks/bench_exit_power.txt``;
    the two rows bracket the chain's upper edge). Nothing is fitted to an edge. None where neither a fit nor
    pulls are stored. The reduced protocols run here, when the report is written (a few seconds each), not as
    stored tasks.

    Returns
    -------
    dict with ``fits`` ({engine: the fit's scalars}), ``pulls`` (:func:`pulled_drags`, keys as strings) and
    ``rows`` (one per model: source engine, model, drag [N s/m], drag_theta2 [N s/(m rad^2)] (0 for a
    table, which the row holds as ``drag_table``: [[ell, [[theta_L, drag], ...]], ...]), up/down f_cr [Hz]
    and outcomes, ``widths`` per direction, Neimark-Sacker [Hz] or ``scan`` saying why there is none; the whole
    exit's row also ``members`` and ``up_values``/``down_values``).
    """
    from reduced.detent import ExitForceFit
    from reduced.floquet import floquet_scan, neimark_sacker_status
    from .pull import DragLaw, DragTable
    from reduced.sweep import frequency_grid

    fits = {}
    for eng in ("reduced", "mujoco") if cfg.exit_fit_freq else ():
        o = outcomes.get(f"light-exit-{eng}-{_fkey(cfg.exit_fit_freq)}")
        if o is not None and o.status == "done" and o.value and o.value.get("fit"):
            fits[eng] = ExitForceFit.from_dict(o.value["fit"])
    pulls = pulled_drags(cfg, outcomes)
    if not fits and not pulls:
        return None
    fl, p = cfg.flare(), cfg.light_params()
    grid = frequency_grid(min(cfg.exit_fit_freq or cfg.protocol_freq, cfg.protocol_freq, NS_SCAN_START),
                          cfg.freq_up_stop, max(cfg.freq_step, 0.05))
    models = [("reduced", "flare alone", None)]
    if "mujoco" in fits:            # the reduced model's own fit, the null control, is reported but adds no rows
        det = fits["mujoco"].detent()
        models += [("mujoco", "flare + fitted drag", dataclasses.replace(det, scale=0.0)),
                   ("mujoco", "flare + fitted drag and ripple", det)]
    tables = {f"ell = {ell:g} m": DragTable.from_points({ell: pd["points"]}) for ell, pd in pulls.items()}
    every = f"ell = {', '.join(f'{ell:g}' for ell in pulls)} m"
    if len(pulls) >= 2:
        tables[every] = DragTable.from_points({ell: pd["points"] for ell, pd in pulls.items()})
    for name, t in tables.items():
        models.append(("mujoco", f"flare + pulled drag ({name})", t.detent()))

    rows = []
    for source, model, det in models:
        row = {"source": source, "model": model, "drag": 0.0 if det is None else det.drag,
               "drag_theta2": 0.0 if det is None else det.drag_theta2, "widths": {}}
        if det is not None and det.drag_table:
            row["drag_table"] = DragTable(det.drag_table).to_dict()["rows"]
        red = ReducedEngine(flare=fl, detent=det)
        for direction in ("up", "down"):
            r = _reduced_protocol(cfg, red, direction)
            row[direction], row[f"{direction}_outcome"] = critical_of(r["row"]), r["row"]["outcome"]
            row["widths"][direction] = [step_widths(r["steps"], r["row"])]
        try:
            scan = floquet_scan(p, grid, flare=fl, detent=det)
            row["neimark_sacker"], row["scan"] = neimark_sacker_status(scan, grid)
        except ParameterError as e:
            row.update(neimark_sacker=None, scan=f"Newton failed ({e})")
        rows.append(row)
    if "mujoco" in fits and fits["mujoco"].residual_bands:   # a fit stored before the bands has none
        f = fits["mujoco"]
        if pulls:
            rows.append(whole_exit_row(cfg, f, tables[every], f"pulled drag ({every})"))
        # and with the drag the orbit fit itself measures: the chain's energy balance on its orbit leaves room
        # for this one, not for the pulled one (benchmarks/bench_exit_power.txt)
        rows.append(whole_exit_row(cfg, f, DragLaw(f.drag, f.drag_theta2), "fitted drag"))
    return {"fit_freq": cfg.exit_fit_freq, "fit_seconds": cfg.exit_fit_seconds, "rows": rows,
            "pulls": {f"{ell:g}": pd for ell, pd in pulls.items()}, "pull_speed": cfg.pull_speed,
            "fits": {eng: {k: v for k, v in f.to_dict().items() if isinstance(v, (int, float))} | {
                "amplitude": list(f.amplitude)} for eng, f in fits.items()}}


#: What the chain's exit-force fit leaves below this frequency [Hz] goes back into the reduced model as
#: tones (:meth:`reduced.detent.ExitForceFit.residual_tones`): the orbit's slow modes and the drive's first
#: harmonics lie below it, contact and hinge vibration above (benchmarks/bench_exit_noise.txt).
RESIDUAL_BELOW = 25.0


def _reduced_protocol(cfg: CrosscheckConfig, engine: ReducedEngine, direction: str) -> dict:
    """Protocol (ii) of ``cfg`` in ``direction`` on a reduced engine from the light rod's orbit, as a stored
    protocol member reads (:func:`reduced.tasks.protocol`: ``row`` and ``steps``)."""
    from reduced.tasks import protocol
    return protocol(engine, cfg.light_params(), "frequency", OrbitStart(), **cfg.protocol_kw(direction))


def whole_exit_row(cfg: CrosscheckConfig, fit, law, drag_name: str, directions=("up", "down"),
                   theta_rate_damping: float = 0.0) -> dict:
    """The reduced model with the flare and every channel of the exit measured on the chain: the drag ``law``
    (a :class:`mjsim.pull.DragLaw`, d_0 clamped at 0 as :meth:`~mjsim.pull.DragLaw.detent` clamps it, or a
    :class:`mjsim.pull.DragTable`; named ``drag_name`` in the row's model), the fitted cell ripple of ``fit`` (a
    :class:`reduced.detent.ExitForceFit` with ``residual_bands``) and what that fit leaves below RESIDUAL_BELOW
    as tones (``benchmarks/bench_exit_channels.txt`` builds the same model channel by channel). Member k of
    ``cfg.detent_phases`` (K) takes the ripple phase psi_fit + 2 pi k / K and the tones' seed k. ``directions``:
    the protocol's directions run (a subset of up and down). ``theta_rate_damping``: the exit's bending-rate
    damping C [N m s] (:class:`reduced.detent.Detent`; default 0, none), named in the row's model where given.

    Returns
    -------
    dict like the other rows of :func:`exit_drag_edges`, with ``members`` (K); per direction ``up``/``down``
    (the median f_cr over the members that lost the rod [Hz], None if none did), ``*_values`` (each member's
    f_cr, None where it was sustained to the limit or diverged), ``*_outcome`` (the outcomes counted), and
    ``widths`` ({direction: [:func:`step_widths` of each member]}); ``neimark_sacker`` None (the tones force the
    model: it has no periodic orbit).
    """
    from .pull import DragTable
    d = law.detent()
    k_max = cfg.detent_phases
    row = {"source": "mujoco", "model": f"flare + {drag_name}, fitted ripple and residual < {RESIDUAL_BELOW:g} Hz",
           "drag": d.drag, "drag_theta2": d.drag_theta2, "members": k_max, "widths": {},
           "neimark_sacker": None, "scan": "forced by the tones: no periodic orbit to follow"}
    if theta_rate_damping:
        row["model"] += f", bending-rate damping {theta_rate_damping:.3g} N m s"
        row["theta_rate_damping"] = theta_rate_damping
    if d.drag_table:
        row["drag_table"] = DragTable(d.drag_table).to_dict()["rows"]
    for direction in directions:
        runs = []
        for k in range(k_max):
            det = dataclasses.replace(fit.detent(psi=fit.psi + 2.0 * math.pi * k / k_max), drag=d.drag,
                                      drag_theta2=d.drag_theta2, drag_table=d.drag_table,
                                      tones=fit.residual_tones(below=RESIDUAL_BELOW, seed=k),
                                      theta_rate_damping=theta_rate_damping)
            runs.append(_reduced_protocol(cfg, ReducedEngine(flare=cfg.flare(), detent=det), direction))
        dist = member_dist([r["row"] for r in runs])
        row[direction] = dist["median"]
        row[f"{direction}_values"] = dist["values"]
        outcomes = [r["row"]["outcome"] for r in runs]
        row[f"{direction}_outcome"] = ", ".join(f"{outcomes.count(o)} {o}" for o in sorted(set(outcomes)))
        row["widths"][direction] = [step_widths(r["steps"], r["row"]) for r in runs]
    return row


def step_widths(steps: list, row: dict) -> dict:
    """How wide one protocol run's orbit was at each sustained step: ``freq`` [Hz] and ``width`` =
    ell_max - ell_min over the step's last ``reduced.sweep.STEP_WINDOW_PERIODS`` periods [m], with how the
    run ended (``end``: its outcome, ``end_value``: the frequency then, None if sustained to the limit). A
    lost step is left out: its window holds the collapse. A periodic orbit's width is its 2f axial swing;
    anything wider is the slow modulation of a torus."""
    held = [s for s in steps if s["outcome"] == "sustained" and "ell_max" in s]
    return {"freq": [float(s["value"]) for s in held], "width": [float(s["ell_max"] - s["ell_min"]) for s in held],
            "end": row.get("outcome"), "end_value": end_of(row)}


def orbit_widths(outcomes: dict, prefix: str) -> dict:
    """{direction: {engine/rule: [step_widths of each member]}} of the protocol tasks under ``prefix``."""
    out: dict = {}
    for direction, who, value in _protocol_runs(outcomes, prefix):
        out.setdefault(direction, {}).setdefault(who, []).append(step_widths(value["steps"], value["row"]))
    return out


def width_summary(members: list) -> dict:
    """Distributions over members of their width in the hold (the protocol's first step) [m], and, over the
    members that lost the rod (``reduced.sweep.LOSS_OUTCOMES``), of their width at the last sustained step
    before the loss [m] and that step's frequency [Hz]; members sustained through no step have no widths.
    ``censored`` and ``diverged`` count the members that were sustained to the limit or diverged."""
    held = [m for m in members if m["width"]]
    lost = [m for m in held if m["end"] in LOSS_OUTCOMES]
    return {"members": len(members), "hold": distribution([m["width"][0] for m in held]),
            "last": distribution([m["width"][-1] for m in lost]),
            "last_freq": distribution([m["freq"][-1] for m in lost]),
            "censored": sum(m["end"] == "sustained" for m in members),
            "diverged": sum(m["end"] == "diverged" for m in members)}


def error_budget(cfg: CrosscheckConfig, outcomes: dict) -> list:
    """Term-by-term account of the light rod's height residual (MuJoCo - reduced) at each frequency."""
    from reduced.tasks import height

    rows = []
    p = cfg.light_params()
    st_mj = cfg.mujoco().model_settings()
    h = st_mj.timestep
    fl = cfg.flare()
    for f in cfg.height_freqs:
        k_mj, k_red = f"light-height-mujoco-{_fkey(f)}", f"light-height-reduced-{_fkey(f)}"
        if k_mj not in outcomes or k_red not in outcomes:
            continue
        mj, red = outcomes[k_mj].value, outcomes[k_red].value
        if mj is None or red is None or mj["row"]["outcome"] != "sustained" or red["row"]["outcome"] != "sustained":
            continue
        ell_red = red["row"]["ell_mean"]
        ell_mj = mj["row"]["ell_mean"]
        st, _ = common_start(p, f, cfg.protocol_freq)
        n = mj["row"]["average_periods"]
        # the chain's integrator damping as extra tip damping (zeta_num = pi f h, free decay)
        zeta_num = math.pi * f * h
        r_damp = height(ReducedEngine(), p.replace(freq=f, zeta=p.zeta + zeta_num), st, cfg.height_seconds, n)["row"]
        # the 2 g rod's distributed lateral inertia
        r_rod = height(ReducedEngine(), p.replace(freq=f, lumping="rayleigh"), st, cfg.height_seconds, n)["row"]
        # the guide's flare, which the rod wraps where its exit curvature exceeds 1/R_f (reduced.flare)
        r_flare = height(ReducedEngine(flare=fl), p.replace(freq=f), st, cfg.height_seconds, n)["row"] \
            if fl is not None else None
        ser = mj["series"]
        t = np.asarray(ser["t"], float)
        sel = t >= t[-1] - n / f - 1e-12
        hx = np.asarray([np.nan if v is None else v for v in ser.get("exit_contact_height", [])], float)
        exit_shift = float(np.nanmean(hx[sel])) if hx.size else math.nan
        row = {"freq": f, "ell_reduced": ell_red, "ell_mujoco": ell_mj, "residual": ell_mj - ell_red,
               "residual_rel": (ell_mj - ell_red) / ell_red,
               # measured: the highest loaded guide contact above the vertex (where the rod leaves the guide)
               "exit_height_mean": exit_shift,
               "ell_mujoco_from_effective_exit": ell_mj - exit_shift if math.isfinite(exit_shift) else None,
               # geometry: arc length the chain spends beyond the configurational shape through its own tip
               "term_geometry": ell_mj - mj["row"]["ell_family_mean"],
               "zeta_num": zeta_num,
               "term_damping": r_damp.get("ell_mean", math.nan) - ell_red,
               "term_rod_inertia": r_rod.get("ell_mean", math.nan) - ell_red,
               "term_flare": None if r_flare is None else r_flare.get("ell_mean", math.nan) - ell_red,
               "term_ds": None}
        k_ds = f"light-height-mujoco-N{2 * cfg.n_segments}-{_fkey(f)}"
        if k_ds in outcomes and outcomes[k_ds].value and outcomes[k_ds].value["row"]["outcome"] == "sustained":
            # the chain's sensitivity to ds (N -> 2N); not extrapolated: the heights at N = 40/80/160 are not
            # monotone (benchmarks/bench_light_rod.txt), the quasi-periodic scatter is of the same size
            row["ell_mujoco_2N"] = outcomes[k_ds].value["row"]["ell_mean"]
            row["term_ds"] = ell_mj - row["ell_mujoco_2N"]
        terms = [row["term_geometry"], row["term_damping"], row["term_rod_inertia"], row["term_flare"], row["term_ds"]]
        row["explained"] = float(sum(x for x in terms if x is not None and math.isfinite(x)))
        row["unexplained"] = row["residual"] - row["explained"]
        row["unexplained_rel"] = row["unexplained"] / ell_red
        rows.append(row)
    return rows
