"""Build the MuJoCo model of the rod through the oscillating sleeve (paper, section 3, Fig. sist).

The sleeve, its drive and its guide come from ``models/scene.xml`` (Menagerie style, loads on its own).
This module adds the rod with :class:`mujoco.MjSpec`:

* a prismatic root ``rod_0`` (the "piston", slide joint ``rod_slide`` along the sleeve axis) that is a
  child of the sleeve body, so the rod inside the sleeve stays straight and has no second exit;
* further segments ``rod_k`` of length ds = L/N joined by hinges ``rod_hinge_k`` about the y axis with
  stiffness B/ds (discrete elastica: a hinge of stiffness k_h = B/ds at each node carries M = B theta'
  with theta' ~ (jump of angle)/ds); a graded chain (``ModelSettings.fine_band``) cuts the stretch of rod
  that passes the exit finer, each hinge with B / ((a + b) / 2) for the segments a, b it joins;
* the real distributed mass gamma*ds per segment with the 2.04 x 25.33 mm strip's inertia;
* collision geometry: one sphere of radius H/2 at every node (capsules are visual only), the evidence
  in ``../shared/NOTES.md`` (a node skin against continuous walls ending in a short bounded flare was the
  only guide that released each node gradually);
* the tip mass ``tip_mass`` (the pair of disks, m_L) rigidly attached at the free end.

Frame: sleeve-frame origin at the exit (site ``sleeve_exit``), z up along the sleeve (the paper's y),
x horizontal (the paper's x, direction of u_g). A positive hinge angle turns the tangent towards +x,
so theta (the sum of hinge angles) follows the reduced model's x' = sin(theta).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import mujoco
import numpy as np

from reduced.parameters import ParameterError, SystemParameters

__all__ = ["GuideSettings", "ModelSettings", "BuiltModel", "build_model", "write_model", "segment_lengths",
           "MODEL_DIR", "SCENE_XML"]


def _model_dir() -> Path:
    """Folder holding the MJCF files ``sleeve.xml`` and ``scene.xml``.

    The checkout keeps them in the top-level ``models/``; pyproject.toml installs that folder as the package
    data ``mjsim.models`` (``package-dir``), so a wheel has them in ``mjsim/models/`` and an editable install
    maps ``mjsim.models`` onto the checkout. ``importlib.resources`` finds either; a bare checkout (nothing
    installed, or an editable install made before that mapping) falls back to ``../models``.
    """
    from importlib.resources import files

    try:
        scene = files("mjsim.models").joinpath("scene.xml")
    except ModuleNotFoundError:                   # bare checkout, or a stale editable install
        scene = None
    if isinstance(scene, Path) and scene.is_file():    # a real file (MuJoCo resolves <include> on disk)
        return scene.parent
    return Path(__file__).resolve().parent.parent / "models"


MODEL_DIR = _model_dir()
SCENE_XML = MODEL_DIR / "scene.xml"

#: Segment count limits: fewer than 4 segments cannot bend through the exit; above 640 the dense
#: serial chain costs more than an hour per simulated second.
N_SEGMENTS_RANGE = (4, 640)
#: Largest timestep at which the discrete integrator stayed stable with stiff contacts (NOTES) [s].
TIMESTEP_RANGE = (1e-6, 5e-4)

#: Rigid root of a model built directly (static tests, `build_model`): the bottom 25 % of the rod is one
#: body. A run sizes its own root from ROOT_INNER_LENGTH instead (mjsim.simulate.run_settings) and releases
#: it when the rod climbs toward it.
ROOT_FRACTION = 0.25
ROOT_INNER_LENGTH = 0.08   # [m] flexible rod kept below the exit at the start of a run (benchmarks/bench_mujoco.txt)

_INTEGRATORS = {
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
_SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "pgs": mujoco.mjtSolver.mjSOL_PGS,
            "cg": mujoco.mjtSolver.mjSOL_CG}
_JACOBIANS = {"dense": mujoco.mjtJacobian.mjJAC_DENSE, "sparse": mujoco.mjtJacobian.mjJAC_SPARSE,
              "auto": mujoco.mjtJacobian.mjJAC_AUTO}


def _require(name: str, ok: bool, allowed: str, value) -> None:
    if not ok:
        raise ParameterError(f"{name} = {value!r} is outside the allowed range {allowed}")


#: The guide exits (``GuideSettings.exit_shape``), the default first.
EXIT_SHAPES = ("ellipsoid", "capsule", "mesh")


@dataclass(frozen=True)
class GuideSettings:
    """The frictionless guide of the sleeve: two continuous walls ending in a bounded flare.

    Parameters
    ----------
    clearance : float
        Gap between a straight rod's node sphere and each wall [m].
    flare_radius : float
        Radius of curvature of the flare at the exit [m]; each node unloads over ~sqrt(2 R H) of travel.
    flare_height : float
        Height of the flare above the exit [m]; nothing higher can touch the guide.
    solref, solimp : tuple
        MuJoCo contact reference and impedance of every guide contact (see models/README.md).
    exit_shape : {'ellipsoid', 'capsule', 'mesh'}
        'ellipsoid': box walls and a bounded ellipsoidal flare of vertex radius R_f, ``flare_height`` tall;
        'capsule': each wall is one capsule of radius R_f whose rounded top is the exit lip (unbounded:
        the lip is a half circle of radius R_f). No contact hands the rod from wall to flare there, where the
        ellipsoid exit's contacts take most of their sliding drag: the capsule's is a third of it and
        hardly grows as ds is refined (benchmarks/bench_contact_drag.txt). But the lip rises R_f beside the
        free rod, which touches it again up to 0.24 m above the exit on the light rod's 2 Hz orbit
        (mjsim.reach): a different sleeve from the paper's free rod above a sharp exit.
        'mesh': each wall one convex mesh whose flat side is the wall and whose top is the default flare's
        ellipse (vertex radius R_f, ``flare_height`` tall, sampled every MESH_LIP_STEP of its arc), so the lip
        is as bounded as the ellipsoid exit's and no contact hands the rod from one geom to another.
    wall_top : float
        Top of the box walls relative to the flare vertex [m], in [-0.005, 0]. At 0 the wall's top edge
        hides behind the flare; below 0 a node pressing into the wall also presses into the flare's lower
        half over the gap and then loses the wall abruptly: a snap-through per cell (-9.7 % cell mean at
        P = 1.8 N with -2 mm, +0.2 % with 0; benchmarks/bench_eshelby.txt).
    sleeve : {'walls', 'rollers'}
        'walls' (default): the continuous walls and flare above. 'rollers': the rig's sleeve, two arrays of
        ``roller_count`` frictionless rollers each (radius ``roller_radius``, pitch ``roller_pitch``, axes
        across the strip's width), facing each other in pairs; the top pair's equator is the exit (z = 0),
        so ell is measured from the same height as with the flare's vertex. Below the rollers the walls go on
        (the rigid root slides there). Frictionless rollers need not spin: a free-spinning frictionless roller
        exerts the same normal force. The rod must collide as capsules (``ModelSettings.collision``): node
        spheres would slip between two rollers.
    roller_radius, roller_pitch : float
        Roller radius and centre-to-centre spacing along the sleeve [m].
    roller_count : int
        Roller pairs from the exit down.
    """

    clearance: float = 0.0            # [m]
    flare_radius: float = 0.6         # R_f [m]
    flare_height: float = 0.05        # h_f [m]
    wall_half_thickness: float = 0.005  # [m]
    solref: tuple = (2e-4, 1.0)       # (time constant [s], damping ratio [-])
    solimp: tuple = (0.9999, 0.9999, 0.001, 0.5, 2.0)
    flare_solref: Optional[tuple] = None   # None: same as the walls
    flare_solimp: Optional[tuple] = None
    mouth_height: float = 0.0          # [m] softer last stretch of the walls below the exit (0: none)
    mouth_solref: Optional[tuple] = None
    mouth_solimp: Optional[tuple] = None
    exit_shape: str = "ellipsoid"      # 'ellipsoid' (bounded flare), 'capsule' or 'mesh' (walls and lip one geom)
    wall_top: float = 0.0              # [m] top of the straight walls relative to the flare vertex (z = 0)
    sleeve: str = "walls"              # 'walls' (continuous, with the flare) or 'rollers' (discrete)
    roller_radius: float = 0.004       # [m]
    roller_pitch: float = 0.012        # [m]
    roller_count: int = 10

    def __post_init__(self) -> None:
        _require("sleeve", self.sleeve in ("walls", "rollers"), "'walls' or 'rollers'", self.sleeve)
        _require("roller_radius", 0.0005 <= self.roller_radius <= 0.05, "[0.0005, 0.05] m", self.roller_radius)
        _require("roller_pitch", 2.0 * self.roller_radius < self.roller_pitch <= 0.2,
                 "(2 roller_radius, 0.2] m (rollers of one array must not overlap)", self.roller_pitch)
        _require("roller_count", isinstance(self.roller_count, (int, np.integer)) and 2 <= self.roller_count <= 200,
                 "integers [2, 200]", self.roller_count)
        _require("clearance", 0.0 <= self.clearance <= 0.01, "[0, 0.01] m", self.clearance)
        _require("flare_radius", self.flare_radius >= 0.0, "[0, inf) m (0: sharp exit)", self.flare_radius)
        _require("flare_height", 0.0 < self.flare_height <= 0.5, "(0, 0.5] m", self.flare_height)
        _require("solref", len(self.solref) == 2, "two numbers", self.solref)
        _require("wall_top", -0.005 <= self.wall_top <= 0.0, "[-0.005, 0] m", self.wall_top)
        _require("exit_shape", self.exit_shape in EXIT_SHAPES, "'ellipsoid', 'capsule' or 'mesh'", self.exit_shape)
        if self.exit_shape != "ellipsoid":
            _require("flare_radius", self.flare_radius > 0.0, f"(0, inf) m for a {self.exit_shape} exit",
                     self.flare_radius)


@dataclass(frozen=True)
class ModelSettings:
    """Numerical and structural settings of the MuJoCo rod (everything that is not physics).

    Parameters
    ----------
    n_segments : int
        N, number of rigid segments of the whole rod, ds = L/N.
    timestep : float
        MuJoCo timestep h [s].
    integrator : str
        'discrete' (default: the only integrator that treats joint stiffness implicitly, NOTES).
    hinge_damping : float
        Material damping as a fraction c of the hinge stiffness: each hinge gets damping c*B/ds
        [N m s/rad], modal zeta_n = c omega_n / 2. 0 = none (the reduced model has tip damping only).
    drive : {'oscillator', 'servo'}
        How the sleeve follows u_g(t) = u_amp cos(omega t + phase). 'oscillator' (default): the sleeve is
        a heavy body (``oscillator_mass``) on its slide with joint stiffness M omega^2, a free harmonic
        oscillator at the drive frequency that MuJoCo steps on its own; :class:`mjsim.simulation.Simulation`
        puts it back on u_g, u_g' at the start of every stepping chunk (every output sample), so MuJoCo can
        run whole samples in one ``mj_step(m, d, nstep)`` call. 'servo': the ``sleeve_drive`` PD loop (gains
        from ``sleeve_mass`` and ``drive_frequency``) with velocity and inertial feed-forward set from Python
        at every step. Both leave the actuators in the model, so states of either load into the other.
    oscillator_mass : float
        Mass of the sleeve in the 'oscillator' drive [kg]. Between two re-phasings the rod's reaction
        F ~ 2 N moves it by F dt^2 / (2 M) ~ 1e-9 m over a 4 ms sample (the servo's tracking error is ~4e-6 m).
    sleeve_mass : float
        Mass of the sleeve body in the 'servo' drive [kg].
    drive_frequency : float
        Bandwidth of the 'servo' drive's PD loop [Hz]; kp = M (2 pi f)^2, kv = 2 M (2 pi f).
    solver : str
        'newton', 'pgs' or 'cg'.
    jacobian : str
        MuJoCo's constraint Jacobian: 'dense' (default), 'sparse' or 'auto' (MuJoCo's choice: sparse from
        nv = 60 up, i.e. every chain finer than N = 80). Dense is 1.2-1.4x faster per step over nv = 28-120
        with the same trajectories to rounding (3e-10 m at the tip after 0.5 s at nv = 73;
        benchmarks/bench_step_profile.txt).
    tip_disk_radius : float
        Radius of the tip disks (visual) [m].
    tip_gyration_radius : float
        Radius of gyration k of the tip mass about the bending axis [m]: rotary inertia J = m_L k^2, which
        the paper neglects. Default 1 mm: J/(m_L ell^2) ~ 6e-6 at ell = 0.4 m, nothing measurable, but a
        positive inertia for MuJoCo. Disks of radius r spinning in the bending plane have k = r / sqrt(2);
        disks clamping the strip's faces (axes across the thickness) k = r / 2 (thin disks).
    rigid_root_segments : int
        Length of the rigid prismatic root ``rod_0`` in segments (default floor(0.25 N)). The bottom of the
        rod that never leaves the sleeve need not bend; making it one body shortens the serial chain.
    root_inner_length : float or None
        For runs [m]: size the root so that this much chain lies inside the sleeve at the start, and
        shorten it when ell comes within 4 cm of its top (default 0.08 m). None: keep
        ``rigid_root_segments`` as given; a run then stops as ``diverged`` if the root reaches the exit.
    collision : {'nodes', 'capsules'}
        Colliding rod geometry: a sphere of radius H/2 at each node (default) or the segment capsules
        (the naive chain of the benchmark).
    fine_band : (float, float) or None
        Graded chain: the external lengths (ell_lo, ell_hi) [m] between which the rod that passes the exit
        is cut finer. The rod at arc length s from its bottom is at the exit when ell = L - s, so every
        segment of the uniform grid ds = L/N that overlaps s in [L - ell_hi, L - ell_lo] is split into
        ``fine_factor`` equal segments; the rest keeps ds. None (default): the uniform chain.
    fine_factor : int
        Segments of the band per segment of the uniform grid (ds_fine = ds / fine_factor), in [2, 8].
    hinge_shift : float
        Hinge phase sigma in [0, 1): every hinge above the rigid root sits sigma * ds_exit nearer the tip
        than on the grid (ds_exit = ds / fine_factor on a graded chain, else ds). The rigid root is that
        much longer and the tip segment that much shorter, so L, the mass and its distribution stay the
        same to O(sigma ds); only which material points are hinges changes, and with it where the cells
        cross the exit. The chain's slow mode depends on this phase (benchmarks/bench_dynamic_detent.txt),
        so an ensemble over sigma (:func:`reduced.ensemble.protocol_ensemble`, ``over='hinge-phase'``)
        samples what a single discretization cannot. Ignored by the clamped cantilever.
    """

    n_segments: int = 80
    timestep: float = 1e-4
    integrator: str = "discrete"
    hinge_damping: float = 0.0        # c [s]
    drive: str = "oscillator"         # 'oscillator' or 'servo'
    oscillator_mass: float = 1e4      # [kg]
    sleeve_mass: float = 5.0          # [kg]
    drive_frequency: float = 50.0     # [Hz]
    solver: str = "newton"
    jacobian: str = "dense"
    iterations: int = 100
    tolerance: float = 1e-10
    tip_disk_radius: float = 0.02     # [m]
    tip_gyration_radius: float = 0.001   # k [m]; J = m_L k^2
    rigid_root_segments: Optional[int] = None   # None: floor(ROOT_FRACTION * N)
    root_inner_length: Optional[float] = ROOT_INNER_LENGTH   # [m]; None: keep rigid_root_segments as given
    collision: str = "nodes"
    guide: GuideSettings = field(default_factory=GuideSettings)
    fine_band: Optional[tuple] = None  # (ell_lo, ell_hi) [m]
    fine_factor: int = 2
    hinge_shift: float = 0.0           # sigma [-], in cells of the exit's ds

    def __post_init__(self) -> None:
        lo, hi = N_SEGMENTS_RANGE
        _require("n_segments", isinstance(self.n_segments, (int, np.integer)) and lo <= self.n_segments <= hi,
                 f"integers [{lo}, {hi}]", self.n_segments)
        if self.rigid_root_segments is None:
            object.__setattr__(self, "rigid_root_segments", max(1, int(ROOT_FRACTION * self.n_segments)))
        _require("rigid_root_segments", isinstance(self.rigid_root_segments, (int, np.integer))
                 and 1 <= self.rigid_root_segments <= self.n_segments - 3,
                 "integers [1, n_segments - 3]", self.rigid_root_segments)
        _require("root_inner_length", self.root_inner_length is None or 0.02 <= self.root_inner_length <= 1.0,
                 "None or [0.02, 1] m", self.root_inner_length)
        _require("collision", self.collision in ("nodes", "capsules"), "'nodes' or 'capsules'", self.collision)
        lo, hi = TIMESTEP_RANGE
        _require("timestep", lo <= self.timestep <= hi, f"[{lo}, {hi}] s", self.timestep)
        _require("integrator", self.integrator in _INTEGRATORS, sorted(_INTEGRATORS), self.integrator)
        _require("solver", self.solver in _SOLVERS, sorted(_SOLVERS), self.solver)
        _require("jacobian", self.jacobian in _JACOBIANS, sorted(_JACOBIANS), self.jacobian)
        _require("hinge_damping", 0.0 <= self.hinge_damping <= 1.0, "[0, 1] s", self.hinge_damping)
        if self.fine_band is not None:
            band = tuple(float(x) for x in self.fine_band)
            _require("fine_band", len(band) == 2 and 0.0 < band[0] < band[1], "(ell_lo, ell_hi) with 0 < ell_lo < ell_hi [m]",
                     self.fine_band)
            object.__setattr__(self, "fine_band", band)
        _require("fine_factor", isinstance(self.fine_factor, (int, np.integer)) and 2 <= self.fine_factor <= 8,
                 "integers [2, 8]", self.fine_factor)
        _require("hinge_shift", isinstance(self.hinge_shift, (int, float, np.floating)) and 0.0 <= self.hinge_shift < 1.0,
                 "[0, 1) cells", self.hinge_shift)
        _require("drive", self.drive in ("oscillator", "servo"), "'oscillator' or 'servo'", self.drive)
        _require("tip_gyration_radius", 1e-4 <= self.tip_gyration_radius <= 0.1, "[1e-4, 0.1] m",
                 self.tip_gyration_radius)
        if self.guide.sleeve == "rollers":
            _require("collision", self.collision == "capsules",
                     "'capsules' with a roller sleeve (node spheres slip between rollers)", self.collision)
        _require("oscillator_mass", 1.0 <= self.oscillator_mass <= 1e8, "[1, 1e8] kg", self.oscillator_mass)
        _require("sleeve_mass", self.sleeve_mass > 0.0, "(0, inf) kg", self.sleeve_mass)
        _require("drive_frequency", self.drive_frequency > 0.0, "(0, inf) Hz", self.drive_frequency)

    def to_dict(self) -> dict:
        """The fields as a JSON-ready dict; ``hinge_shift`` only where it is not 0 and ``jacobian`` only
        where it is not 'dense', so that the grid-phase chain's records (store fingerprints, state files,
        continuation caches) do not depend on them (the Jacobian's layout changes rounding, not physics)."""
        import dataclasses
        d = dataclasses.asdict(self)
        if not self.hinge_shift:
            d.pop("hinge_shift")
        if self.jacobian == "dense":
            d.pop("jacobian")
        return d

    def replace(self, **changes) -> "ModelSettings":
        """A copy with some fields changed; a new ``n_segments`` re-derives the default rigid root."""
        import dataclasses
        if "n_segments" in changes and "rigid_root_segments" not in changes:
            changes["rigid_root_segments"] = None
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class BuiltModel:
    """A compiled model with the indices the simulation needs.

    Attributes
    ----------
    ell0 : float
        External length ell at qpos(rod_slide) = 0 [m]; ell = ell0 + q_slide.
    ds : float
        The uniform grid's segment length L/N [m] (the rigid root, the injection length and the root
        release count in it); a graded chain's band has ds / fine_factor.
    node_s : ndarray
        Arc length of the chain's nodes from the rod's bottom end: the bottom, every hinge, the tip [m].
    hinge_dual : ndarray
        Dual cell of each hinge, (a + b) / 2 for the segments a, b it joins [m]: curvature = angle / dual.
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    params: SystemParameters
    settings: ModelSettings
    ell0: float
    ds: float
    clamped: bool
    sleeve_qpos: int
    sleeve_dof: int
    slide_qpos: Optional[int]
    slide_dof: Optional[int]
    hinge_qpos: np.ndarray
    hinge_dof: np.ndarray
    hinge_s: np.ndarray       # arc length of each hinge from the rod bottom [m]
    hinge_dual: np.ndarray    # length of each hinge's dual cell (half the two segments it joins) [m]: k = B / dual
    node_s: np.ndarray        # arc length of the chain's nodes: bottom, hinges, tip [m]
    tip_body: int
    tip_segment_body: int
    exit_site: int
    node_geoms: np.ndarray
    rod_contact_geoms: np.ndarray   # the rod's geoms that collide with the guide (node spheres or capsules)
    guide_geoms: np.ndarray
    hold_equality: Optional[int]

    def xml(self) -> str:
        """The compiled model as MJCF text (exactly what a run uses)."""
        return self.spec.to_xml()

    @property
    def ell_cap(self) -> float:
        """External length at which the rigid root's top reaches the exit [m]: L - n_root ds - sigma ds_exit."""
        return float(self.params.rod_length - self.node_s[1]) if not self.clamped else float("nan")

    @property
    def shift(self) -> float:
        """How far every hinge above the root sits off the grid, toward the tip [m] (``hinge_shift`` cells;
        0 for the clamped cantilever, which ignores it)."""
        return 0.0 if self.clamped else hinge_offset(self.params.rod_length, self.settings)


def _band_pieces(rod_length: float, n_segments: int, fine_band: Optional[tuple], fine_factor: int) -> list:
    """Segments each grid segment of ds = L/N is cut into: ``fine_factor`` where it overlaps the material band
    s in [L - ell_hi, L - ell_lo] of ``fine_band = (ell_lo, ell_hi)`` (the rod at the exit while ell is in the
    band), else 1."""
    L, N = rod_length, int(n_segments)
    if fine_band is None:
        return [1] * N
    ds = L / N
    s_lo, s_hi = L - fine_band[1], L - fine_band[0]
    return [fine_factor if ((k + 1) * ds > s_lo and k * ds < s_hi) else 1 for k in range(N)]


def hinge_offset(rod_length: float, settings: "ModelSettings") -> float:
    """sigma * ds_exit [m]: how far ``settings.hinge_shift`` moves the hinges toward the tip."""
    ds = rod_length / int(settings.n_segments)
    return float(settings.hinge_shift) * (ds if settings.fine_band is None else ds / settings.fine_factor)


def segment_lengths(rod_length: float, n_segments: int, fine_band: Optional[tuple] = None,
                    fine_factor: int = 2) -> list:
    """Lengths of the chain's segments from the rod's bottom end [m]: the grid ds = L/N, each grid segment
    overlapping ``fine_band``'s material band split into ``fine_factor`` equal parts. Grid nodes stay nodes,
    so a rigid root of whole grid segments is the same body in the graded and the uniform chain."""
    ds = rod_length / int(n_segments)
    return [ds / k for k in _band_pieces(rod_length, n_segments, fine_band, fine_factor) for _ in range(k)]


def _strip_inertia(mass: float, length: float, width: float, thickness: float) -> list:
    """Principal inertia of a rectangular strip segment about its centre, axes (x: thickness side,
    y: width side, z: along the rod) [kg m^2]."""
    return [mass * (length ** 2 + width ** 2) / 12.0,      # about x
            mass * (length ** 2 + thickness ** 2) / 12.0,  # about y (bending axis)
            mass * (width ** 2 + thickness ** 2) / 12.0]   # about z


def _configure_guide(spec: mujoco.MjSpec, p: SystemParameters, g: GuideSettings, ell_max_inside: float):
    """Resize the guide geoms of scene.xml for the strip thickness H and rod length L."""
    H = p.rod_thickness
    xw = 0.5 * H + g.clearance
    depth = ell_max_inside + 0.05
    wall_top = g.wall_top if g.flare_radius > 0 else 0.0
    for side, sgn in (("left", -1.0), ("right", 1.0)):
        wall = spec.geom(f"guide_wall_{side}")
        top = wall_top - g.mouth_height
        wall.size = [g.wall_half_thickness, 0.5 * p.rod_width + 0.005, 0.5 * (depth + top)]
        wall.pos = [sgn * (xw + g.wall_half_thickness), 0.0, 0.5 * (top - depth)]
        if g.mouth_height > 0:
            sleeve = spec.body("sleeve")
            sleeve.add_geom(name=f"guide_mouth_{side}", default=spec.find_default("guide"),
                            type=mujoco.mjtGeom.mjGEOM_BOX,
                            size=[g.wall_half_thickness, 0.5 * p.rod_width + 0.005, 0.5 * g.mouth_height],
                            pos=[sgn * (xw + g.wall_half_thickness), 0.0, wall_top - 0.5 * g.mouth_height],
                            solref=list(g.mouth_solref or g.solref), solimp=list(g.mouth_solimp or g.solimp))
        wall.solref = list(g.solref)
        wall.solimp = list(g.solimp)
        housing = spec.geom(f"sleeve_housing_{side}")
        housing.size = [0.006, 0.5 * p.rod_width + 0.01, 0.5 * depth]
        housing.pos = [sgn * (xw + 2 * g.wall_half_thickness + 0.006), 0.0, -0.5 * depth]
        flare = spec.geom(f"guide_flare_{side}")
        if g.sleeve == "rollers":
            # the rig's sleeve: rollers from the exit down, the walls below them
            bottom = -(g.roller_count - 1) * g.roller_pitch - g.roller_radius
            wall.size = [g.wall_half_thickness, 0.5 * p.rod_width + 0.005, 0.5 * (depth + bottom)]
            wall.pos = [sgn * (xw + g.wall_half_thickness), 0.0, 0.5 * (bottom - depth)]
            half_w = 0.5 * p.rod_width + 0.005
            x = sgn * (xw + g.roller_radius)
            sleeve = spec.body("sleeve")
            for k in range(g.roller_count):
                z = -k * g.roller_pitch
                sleeve.add_geom(
                    name=f"guide_roller_{side}_{k}", default=spec.find_default("guide"),
                    type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[g.roller_radius, 0, 0],
                    fromto=[x, -half_w, z, x, half_w, z], solref=list(g.solref), solimp=list(g.solimp))
            spec.delete(flare)
            continue
        if g.exit_shape == "capsule":
            # one geom per side: its straight side is the wall, its rounded top the exit lip of radius R_f,
            # tangent to the wall at z = 0; no second geom overlaps the junction
            half = 0.5 * depth
            wall.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            wall.size = [g.flare_radius, half, 0.0]
            wall.pos = [sgn * (xw + g.flare_radius), 0.0, -half]
            spec.delete(flare)
        elif g.exit_shape == "mesh":
            # one convex geom per side: the wall's flat side from the bottom up to z = 0, then the flare's
            # ellipse up to its top; the hull of the profile's points extruded across the strip's width
            mesh = spec.add_mesh(name=f"guide_exit_mesh_{side}", uservert=_exit_mesh_vertices(
                sgn, xw, depth, g.flare_radius, g.flare_height, 2.0 * g.wall_half_thickness,
                0.5 * p.rod_width + 0.005).ravel().tolist())
            wall.type = mujoco.mjtGeom.mjGEOM_MESH
            wall.meshname = mesh.name
            wall.pos = [0.0, 0.0, 0.0]
            spec.delete(flare)
        elif g.flare_radius > 0:
            a = g.flare_height ** 2 / g.flare_radius   # ellipse vertex curvature c^2/a = R
            flare.size = [a, 0.5 * p.rod_width + 0.005, g.flare_height]
            flare.pos = [sgn * (xw + a), 0.0, 0.0]
            flare.solref = list(g.flare_solref or g.solref)
            flare.solimp = list(g.flare_solimp or g.solimp)
        else:
            spec.delete(flare)


#: The mesh exit's lip: the largest arc between its profile points [m] (its chords sag 2e-8 m on R_f = 0.6 m).
MESH_LIP_STEP = 0.0003


def _exit_mesh_vertices(sgn: float, xw: float, depth: float, radius: float, height: float, thickness: float,
                        half_width: float) -> np.ndarray:
    """Vertices (n, 3) of one side's convex exit mesh in the sleeve's frame: the profile x = sgn (xw + g(z)),
    g = 0 on the wall (z from -depth to 0) and the flare's ellipse g = a (1 - sqrt(1 - (z/c)^2)) above
    (a = c^2 / R_f, c = ``height``) up to z = c, closed by a back face ``thickness`` out from the wall, each
    point at y = +-half_width."""
    a = height ** 2 / radius
    # the lip's points evenly in the ellipse's angle t: the arc between two is at most max(a, c) dt
    n = max(8, int(math.ceil(0.5 * math.pi * max(a, height) / MESH_LIP_STEP)))
    t = np.linspace(0.0, 0.5 * math.pi, n + 1)
    lip = np.column_stack([a * (1.0 - np.cos(t)), height * np.sin(t)])
    back = max(thickness, 1.5 * a)
    prof = np.vstack([[[0.0, -depth]], lip, [[back, height], [back, -depth]]])
    out = []
    for gx, z in prof:
        for y in (-half_width, half_width):
            out.append([sgn * (xw + gx), y, z])
    return np.array(out)


def build_model(params: SystemParameters, settings: ModelSettings = ModelSettings(), *,
                ell: float = 0.4, clamped: bool = False, hold: bool = True) -> BuiltModel:
    """Build and compile the sleeve + rod model.

    Parameters
    ----------
    params : SystemParameters
        Physics (m_L, gamma L, B, L, strip cross-section, g).
    settings : ModelSettings
        Segment count, timestep, integrator, guide.
    ell : float
        External length ell at qpos = 0 [m], in (2 ds, L - ds). For ``clamped=True`` it is rounded to
        a whole number n of segments and the rod is clamped at the exit.
    clamped : bool
        If True, build a cantilever of external length n ds clamped at the exit with its first hinge ds/2
        from the clamp (hinges at (i + 1/2) ds; a hinge at the clamp is O(1/n) too soft), no guide and
        no axial freedom. Used by the static and frequency validations.
    hold : bool
        Add the equality ``rod_hold`` that can lock ``rod_slide`` (hold-and-release start, static tests);
        it is created inactive.

    Returns
    -------
    BuiltModel
    """
    p, st = params, settings
    N = int(st.n_segments)
    L = p.rod_length
    ds = L / N
    top = L - (1 if clamped else st.rigid_root_segments) * ds - (0.0 if clamped else hinge_offset(L, st))
    _require("ell", 2 * ds < ell < top, f"({2 * ds:.4g}, {top:.4g}) m (2 ds, L - n_root ds - sigma ds_exit)", ell)
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    spec.option.timestep = st.timestep
    spec.option.integrator = _INTEGRATORS[st.integrator]
    spec.option.solver = _SOLVERS[st.solver]
    spec.option.jacobian = _JACOBIANS[st.jacobian]
    spec.option.iterations = st.iterations
    spec.option.tolerance = st.tolerance
    spec.option.gravity = [0.0, 0.0, -p.gravity]
    for key in list(spec.keys):
        spec.delete(key)

    sleeve = spec.body("sleeve")
    if st.drive == "servo":
        sleeve.mass = st.sleeve_mass
        wn = 2 * math.pi * st.drive_frequency
        total_mass = st.sleeve_mass + p.tip_mass + p.rod_mass
        spec.actuator("sleeve_drive").gainprm[0] = total_mass * wn ** 2
        spec.actuator("sleeve_drive").biasprm[1] = -total_mass * wn ** 2
        spec.actuator("sleeve_drive_velocity").gainprm[0] = 2 * total_mass * wn
        spec.actuator("sleeve_drive_velocity").biasprm[2] = -2 * total_mass * wn
    else:
        # a free oscillator at the drive frequency; the actuators stay (same state layout) with zero gains,
        # so no velocity feedback enters the discrete integrator's implicit (M - h D) factorization
        sleeve.mass = st.oscillator_mass
        spec.joint("sleeve_slide").stiffness = [st.oscillator_mass * p.omega ** 2, 0.0, 0.0]
        for name in ("sleeve_drive", "sleeve_drive_velocity"):
            spec.actuator(name).gainprm[0] = 0.0
            spec.actuator(name).biasprm[:3] = [0.0, 0.0, 0.0]

    H, W = p.rod_thickness, p.rod_width
    gamma = p.rod_density
    k_hinge = p.bending_stiffness / ds
    seg_min_mass = 1e-9   # MuJoCo rejects massless moving bodies; a nanogram is physically nothing
    node_r = 0.5 * H

    def add_segment(parent, name, pos, length, joint, dual=None):
        body = parent.add_body(name=name, pos=pos)
        m = max(gamma * length, seg_min_mass)
        body.mass = m
        body.ipos = [0.0, 0.0, 0.5 * length]
        body.inertia = _strip_inertia(m, length, W, H)
        body.explicitinertial = True
        body.gravcomp = 1.0 - p.rod_weight    # 0 for the physical rod; an exact -(1 - w) m g at the body's COM
        if joint == "slide":
            body.add_joint(name="rod_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
        elif joint is not None:
            j = body.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
            k = k_hinge if dual is None else p.bending_stiffness / dual    # B / ds, or B / dual cell (graded)
            j.stiffness = [k, 0.0, 0.0]
            j.damping = [st.hinge_damping * k, 0.0, 0.0]
        body.add_geom(name=f"{name}_capsule", default=spec.find_default("rod_visual"),
                      type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, length], size=[0.5 * H, 0, 0])
        return body

    hinge_names = []
    if clamped:
        n = max(2, int(round(ell / ds)))
        ell = n * ds
        lengths = [ds] * (n - 1) + [0.5 * ds]
        root = sleeve.add_body(name="rod_0", pos=[0, 0, 0])   # the clamp: rigid with the sleeve
        root.mass, root.inertia, root.explicitinertial = 1e-6, [1e-12] * 3, True
        parent, z = root, 0.5 * ds
        for k, length in enumerate(lengths, start=1):
            jn = f"rod_hinge_{k}"
            body = add_segment(parent, f"rod_{k}", [0, 0, z], length, jn)
            body.add_geom(name=f"rod_node_{k}", default=spec.find_default("rod_node"),
                          type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[node_r, 0, 0], contype=0)
            hinge_names.append(jn)
            parent, z = body, length
        hinge_s = (L - ell) + 0.5 * ds + ds * np.arange(n)
        hinge_dual = [ds] * n
        last = parent
        tip_pos = lengths[-1]
        for side in ("left", "right"):
            for kind in ("wall", "flare"):
                try:
                    spec.delete(spec.geom(f"guide_{kind}_{side}"))
                except Exception:
                    pass
    else:
        _configure_guide(spec, p, st.guide, L - 2 * ds)
        z_bottom = ell - L
        n_root = int(st.rigid_root_segments)
        lengths = segment_lengths(L, N, st.fine_band, st.fine_factor)
        # the root is the first n_root grid segments (any band below its top is inside the rigid body)
        j_root = sum(_band_pieces(L, N, st.fine_band, st.fine_factor)[:n_root])
        # the hinge phase: the root grows and the tip segment shrinks by the same offset
        shift = hinge_offset(L, st)
        lengths[-1] -= shift
        root = add_segment(sleeve, "rod_0", [0, 0, z_bottom], n_root * ds + shift, "slide")
        parent, z = root, n_root * ds + shift
        hinge_dual = []
        graded = st.fine_band is not None or shift > 0.0
        for k in range(j_root, len(lengths)):
            jn = f"rod_hinge_{k}"
            seg = lengths[k]
            dual = 0.5 * (lengths[k - 1] + seg)
            body = add_segment(parent, f"rod_{k}", [0, 0, z], seg, jn, dual if graded else None)
            body.add_geom(name=f"rod_node_{k}", default=spec.find_default("rod_node"),
                          type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[node_r, 0, 0],
                          contype=1 if st.collision == "nodes" else 0)
            if st.collision == "capsules":
                cap = spec.geom(f"rod_{k}_capsule")
                cap.contype, cap.condim = 1, 1
            hinge_names.append(jn)
            hinge_dual.append(dual)
            parent, z = body, seg
        if not graded:
            hinge_s = ds * np.arange(n_root, N)
        else:
            hinge_s = np.cumsum([0.0] + lengths)[j_root:len(lengths)] + shift
        last = parent
        tip_pos = z
        n_nodes = len(lengths)

    tip = last.add_body(name="tip_mass", pos=[0, 0, tip_pos])
    tip.mass = max(p.tip_mass, seg_min_mass)
    # rotary inertia J = m_L k^2 about every axis (only the bending axis y is excited); the paper neglects
    # it, and the default k = 1 mm keeps MuJoCo's inertia positive without a measurable rotary term
    tip.ipos = [0.0, 0.0, 0.0]
    tip.iquat = [1.0, 0.0, 0.0, 0.0]
    tip.inertia = [tip.mass * st.tip_gyration_radius ** 2] * 3
    tip.explicitinertial = True
    tip.add_geom(name="tip_disks", default=spec.find_default("tip_mass"), type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                 size=[st.tip_disk_radius, 0.004, 0], quat=[math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0])
    if not clamped:
        tip.add_geom(name=f"rod_node_{n_nodes}", default=spec.find_default("rod_node"),
                     type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[node_r, 0, 0],
                     contype=1 if st.collision == "nodes" else 0)
    tip.add_site(name="tip", size=[0.003, 0, 0])

    if hold and not clamped:
        eq = spec.add_equality(name="rod_hold", type=mujoco.mjtEq.mjEQ_JOINT, name1="rod_slide")
        eq.data[0] = 0.0
        eq.active = False
        eq.solref = [2e-3, 1.0]

    model = spec.compile()
    jid = lambda nm: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, nm)
    bid = lambda nm: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, nm)
    hinge_ids = np.array([jid(nm) for nm in hinge_names])
    slide = None if clamped else jid("rod_slide")
    node_geoms = np.array([i for i in range(model.ngeom)
                           if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "").startswith("rod_node_")])
    rod_contact_geoms = np.array([i for i in range(model.ngeom) if model.geom_contype[i]
                                  and (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "").startswith("rod_")],
                                 dtype=int)
    guide_geoms = np.array([i for i in range(model.ngeom)
                            if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "").startswith("guide_")])
    return BuiltModel(
        spec=spec, model=model, params=p, settings=st, ell0=float(ell), ds=ds, clamped=clamped,
        sleeve_qpos=int(model.jnt_qposadr[jid("sleeve_slide")]), sleeve_dof=int(model.jnt_dofadr[jid("sleeve_slide")]),
        slide_qpos=None if slide is None else int(model.jnt_qposadr[slide]),
        slide_dof=None if slide is None else int(model.jnt_dofadr[slide]),
        hinge_qpos=model.jnt_qposadr[hinge_ids].astype(int), hinge_dof=model.jnt_dofadr[hinge_ids].astype(int),
        hinge_s=np.asarray(hinge_s, dtype=float), hinge_dual=np.asarray(hinge_dual, dtype=float),
        node_s=np.concatenate([[0.0] if not clamped else [L - ell], np.asarray(hinge_s, dtype=float), [L]]),
        tip_body=bid("tip_mass"), tip_segment_body=bid(f"rod_{len(hinge_names) if clamped else n_nodes - 1}"),
        exit_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "sleeve_exit"),
        node_geoms=node_geoms, rod_contact_geoms=rod_contact_geoms, guide_geoms=guide_geoms,
        hold_equality=None if (clamped or not hold) else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "rod_hold"),
    )


def write_model(params: SystemParameters, path, settings: ModelSettings = ModelSettings(), *,
                ell: Optional[float] = None) -> Path:
    """Write the compiled MJCF of the model a run with these inputs uses.

    Parameters
    ----------
    params : SystemParameters
    path : path-like
        Output ``.xml`` file.
    settings : ModelSettings
    ell : float, optional
        External length at qpos = 0 [m]; default: half the rod length.

    Returns
    -------
    Path of the written file.
    """
    built = build_model(params, settings, ell=0.5 * params.rod_length if ell is None else ell)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(built.xml())
    return path
