"""What a rendered frame shows: a styled copy of the compiled model, the decorations and the camera.

Everything here acts on a *copy* of the run's compiled model (``copy.deepcopy(built.model)``) with its
own ``MjData``, set from recorded joint positions and never stepped: the simulated model and its
trajectory are untouched. The copy gets a plain light background (a lab wall), a rod drawn
``rod_scale`` times its real thickness (the 2 mm edge of the strip is under two pixels at a framing
that shows the whole rod), no floor and no skybox. Decorations are ``mjvScene`` user geoms added after
:func:`mujoco.mjv_updateScene`: the wall, the roller sleeve (rails and rollers moving with the exit),
the tip mass as the rig's pair of disks, the tip trace (a green line fading into the wall with age) and the
reduced model's ghost (a translucent band along its elastica).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Optional

import mujoco
import numpy as np

__all__ = ["Look", "CameraPose", "frame_camera", "project", "COLORS"]

#: RGBA colours of the scene, by role.
COLORS = {
    "wall": (0.86, 0.86, 0.83, 1.0),
    "rod": (0.06, 0.18, 0.62, 1.0),
    "trace": (0.0, 0.78, 0.10, 1.0),
    "ghost": (1.0, 0.45, 0.0, 0.38),
    "disk": (0.78, 0.60, 0.22, 1.0),
    "bolt": (0.25, 0.22, 0.20, 1.0),
    "roller": (0.22, 0.24, 0.27, 1.0),
    "rail": (0.45, 0.48, 0.52, 1.0),
    "plate": (0.62, 0.65, 0.70, 1.0),
}
#: Roller radius and pitch of the drawn sleeve [m] (decoration only: the guide is the model's walls).
ROLLER_RADIUS = 0.005
ROLLER_PITCH = 0.016
#: Narrowest the rod is drawn [px] (a thinner line breaks up into dashes).
MIN_ROD_PX = 2.0
#: Slices and stacks of curved geoms in 'fast' quality (MuJoCo's defaults: 28 and 16).
FAST_SLICES = 12
FAST_STACKS = 6
#: Geom of the trace's segments.
TRACE_GEOM = mujoco.mjtGeom.mjGEOM_CAPSULE
#: Distance of the wall behind the rod [m].
WALL_DISTANCE = 0.25
#: Camera field of view of the 'auto' framing [deg] and the margin around the recorded motion [-].
AUTO_FOVY = 30.0
AUTO_MARGIN = 0.12


@dataclass(frozen=True)
class CameraPose:
    """A camera as MuJoCo computes it (``d.cam_xpos``, ``d.cam_xmat``, ``m.cam_fovy``): position [m],
    orientation (row-major 3x3 whose columns are the camera's x, y, z axes in world coordinates; the
    camera looks along -z with x to the right and y up) and vertical field of view [deg]."""

    pos: tuple
    xmat: tuple
    fovy: float

    def to_dict(self) -> dict:
        return {"pos": list(self.pos), "xmat": list(self.xmat), "fovy": self.fovy}


def project(points, pose: CameraPose, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (column, row) of world points [m] for a pinhole camera ``pose``."""
    p = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(pose.pos)
    R = np.asarray(pose.xmat, dtype=float).reshape(3, 3)   # d.cam_xmat: columns are the camera axes
    c = p @ R
    f = 0.5 * height / math.tan(math.radians(pose.fovy) / 2.0)
    return np.column_stack([0.5 * width + f * c[:, 0] / -c[:, 2], 0.5 * height - f * c[:, 1] / -c[:, 2]])


def frame_camera(tip_world: np.ndarray, exit_world: np.ndarray, aspect: float, below: float,
                 fovy: float = AUTO_FOVY, margin: float = AUTO_MARGIN, extra_x: float = 0.0,
                 left_reserve: float = 0.0, top_reserve: float = 0.0):
    """(camera position, fovy) of a front camera (looking along +y) that frames the recorded motion.

    Parameters
    ----------
    tip_world, exit_world : (n, 3) arrays
        Recorded tip and exit positions [m].
    aspect : float
        Image width / height.
    below : float
        Length of sleeve shown below the lowest exit position [m].
    extra_x : float
        Added around the tip's range (the tip disks' radius) [m].
    left_reserve, top_reserve : float
        Fractions of the image width (left) and height (top) kept free for text [-].
    """
    pts = np.vstack([tip_world, exit_world])
    x0, x1 = pts[:, 0].min() - extra_x, pts[:, 0].max() + extra_x
    z0, z1 = exit_world[:, 2].min() - below, tip_world[:, 2].max() + extra_x
    w, h = x1 - x0, z1 - z0
    if w < 0.6 * h:                 # the sleeve and rod stay centred, never a close-up of a sliver
        x0, x1 = 0.5 * (x0 + x1) - 0.3 * h, 0.5 * (x0 + x1) + 0.3 * h
        w = x1 - x0
    x0, x1 = x0 - margin * w, x1 + margin * w
    z0, z1 = z0 - margin * h, z1 + margin * h
    z1 += top_reserve / (1.0 - top_reserve) * (z1 - z0)
    w, h = x1 - x0, z1 - z0
    t = math.tan(math.radians(fovy) / 2.0)
    dist = max(0.5 * h / t, 0.5 * w / (1.0 - left_reserve) / (t * aspect))
    visible_w = 2.0 * dist * t * aspect
    # the motion is centred in the part of the image right of the reserve
    cx = 0.5 * (x0 + x1) - 0.5 * left_reserve * visible_w
    y_plane = float(np.mean(tip_world[:, 1]))
    return np.array([cx, y_plane - dist, 0.5 * (z0 + z1)]), float(fovy)


def _geom_ids(model, prefix: str = "", suffix: str = "") -> list:
    return [i for i in range(model.ngeom)
            if (model.geom(i).name or "").startswith(prefix) and (model.geom(i).name or "").endswith(suffix)]


class Look:
    """A styled render copy of one compiled model, its renderer and its decorations.

    Parameters
    ----------
    built : mjsim.builder.BuiltModel
        The run's model (copied, never modified).
    width, height : int
        Frame size [px].
    rod_scale : float
        Visual thickness of the rod over its real thickness H [-] (at least :data:`MIN_ROD_PX` pixels).
    quality : {'fast', 'high'}
        'fast': no shadows, reflections or multisampling (software rendering); 'high': shadows from the key
        light and 4x multisampling (for a machine with a GPU).
    camera : str
        'auto' (``camera_pos``/``camera_fovy`` placed on the 'front' camera of the copy) or a camera name.
    """

    def __init__(self, built, width: int, height: int, *, rod_scale: float = 3.0, quality: str = "fast",
                 camera: str = "auto", camera_pos=None, camera_fovy: float = AUTO_FOVY):
        self.built = built
        p = built.params
        m = copy.deepcopy(built.model)
        self.m = m
        self.width, self.height = width, height
        self.H_vis = p.rod_thickness * rod_scale
        self.W = p.rod_width
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, height)
        high = quality == "high"
        m.vis.quality.shadowsize = 4096 if high else 0
        m.vis.quality.offsamples = 4 if high else 0
        for i in range(m.nlight):
            m.light_castshadow[i] = 1 if (high and i == 0) else 0
        m.mat_reflectance[:] = 0.0
        if not high:
            # llvmpipe's cost grows with the triangles drawn: coarser capsules and cylinders than the
            # default 28 x 16 nearly halve a frame, and at these sizes look the same
            m.vis.quality.numslices = FAST_SLICES
            m.vis.quality.numstacks = FAST_STACKS
        # lights that add up to about one on a surface facing the camera: a light wall, not a white one
        m.vis.headlight.ambient[:] = 0.25
        m.vis.headlight.diffuse[:] = 0.20
        m.vis.headlight.specular[:] = 0.05
        if m.nlight:
            m.light_diffuse[0] = 0.40
            m.light_diffuse[1:] = np.minimum(m.light_diffuse[1:], 0.15)
            m.light_ambient[:] = 0.0
            m.light_specular[:] = 0.1
        hide = 5
        for name in ("floor", "tip_disks", "sleeve_housing_left", "sleeve_housing_right"):
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
            if gid >= 0:
                m.geom_group[gid] = hide
        if camera == "auto" and camera_pos is not None:
            cam_y, fovy = float(camera_pos[1]), float(camera_fovy)
        else:
            c0 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "front" if camera == "auto" else camera)
            cam_y, fovy = (float(m.cam_pos[c0][1]), float(m.cam_fovy[c0])) if c0 >= 0 else (-1.0, 40.0)
        # never thinner than MIN_ROD_PX pixels at the rod's plane (y = 0), whatever the frame size
        mpp = 2.0 * abs(cam_y) * math.tan(math.radians(fovy) / 2.0) / height
        self.H_vis = max(self.H_vis, MIN_ROD_PX * mpp)
        caps = _geom_ids(m, "rod_", "_capsule")
        m.geom_size[caps, 0] = 0.5 * self.H_vis
        m.geom_rbound[caps] += 0.5 * (self.H_vis - p.rod_thickness)
        m.geom_rgba[caps] = COLORS["rod"]
        m.geom_matid[caps] = -1
        if camera == "auto":
            cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "front")
            if camera_pos is not None:
                m.cam_pos[cid] = camera_pos
                m.cam_pos0[cid] = camera_pos
                m.cam_fovy[cid] = camera_fovy
        else:
            cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            if cid < 0:
                raise ValueError(f"camera = {camera!r} is not a camera of the model (auto, front, exit_closeup)")
        self.cam = cid
        self.d = mujoco.MjData(m)
        self.opt = mujoco.MjvOption()
        self.opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]
        self.opt.sitegroup[:] = 0
        self.renderer = mujoco.Renderer(m, height, width, max_geom=2000)
        fl = self.renderer.scene.flags
        fl[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        fl[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        fl[mujoco.mjtRndFlag.mjRND_SHADOW] = 1 if high else 0
        fl[mujoco.mjtRndFlag.mjRND_HAZE] = 0
        fl[mujoco.mjtRndFlag.mjRND_FOG] = 0
        self._eye = np.eye(3).ravel()
        gh = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "sleeve_housing_left")
        self.sleeve_depth = 2.0 * float(built.model.geom_size[gh, 2]) if gh >= 0 else 0.8
        self.disk_radius = float(built.settings.tip_disk_radius)

    # ---- state ---------------------------------------------------------------------------------
    def set_qpos(self, qpos: np.ndarray) -> None:
        """Pose the copy at recorded joint positions (kinematics and cameras only)."""
        d = self.d
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.m, d)
        mujoco.mj_comPos(self.m, d)
        mujoco.mj_camlight(self.m, d)

    @property
    def tip(self) -> np.ndarray:
        return self.d.xpos[self.built.tip_body]

    @property
    def exit(self) -> np.ndarray:
        return self.d.site_xpos[self.built.exit_site]

    def camera_pose(self) -> CameraPose:
        c = self.cam
        return CameraPose(tuple(float(v) for v in self.d.cam_xpos[c]), tuple(float(v) for v in self.d.cam_xmat[c]),
                          float(self.m.cam_fovy[c]))

    def metres_per_pixel(self) -> float:
        """Size of a pixel at the rod's plane [m]."""
        pose = self.camera_pose()
        dist = abs(self.tip[1] - pose.pos[1])
        return 2.0 * dist * math.tan(math.radians(pose.fovy) / 2.0) / self.height

    # ---- user geoms ----------------------------------------------------------------------------
    def _add(self, scn, gtype, size, pos, mat=None, rgba=(1, 1, 1, 1), emission: float = 0.0):
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, gtype, np.asarray(size, dtype=float), np.asarray(pos, dtype=float),
                            self._eye if mat is None else mat, np.asarray(rgba, dtype=np.float32))
        g.emission = emission
        g.specular = 0.2
        scn.ngeom += 1
        return g

    def _segments(self, scn, pts: np.ndarray, radius: float, rgba: np.ndarray, emission: float,
                  gtype=mujoco.mjtGeom.mjGEOM_CAPSULE) -> None:
        """Capsules (or cylinders) joining consecutive points; rgba is one colour or one per segment."""
        rgba = np.asarray(rgba, dtype=np.float32)
        per = rgba.ndim == 2
        cap = gtype
        zero = np.zeros(3)
        for i in range(len(pts) - 1):
            if scn.ngeom >= scn.maxgeom:
                return
            a, b = pts[i], pts[i + 1]
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, cap, zero, zero, self._eye, rgba[i] if per else rgba)
            mujoco.mjv_connector(g, cap, radius, a, b)
            g.emission = emission
            g.specular = 0.0
            g.castshadow = 0         # a drawn path and a ghost throw no shadow in 'high' quality
            scn.ngeom += 1

    def _wall(self, scn) -> None:
        pose = self.camera_pose()
        ex = self.exit
        y = ex[1] + WALL_DISTANCE
        dist = y - pose.pos[1]
        half = 2.0 * dist * math.tan(math.radians(pose.fovy) / 2.0) * max(1.0, self.width / self.height)
        self._add(scn, mujoco.mjtGeom.mjGEOM_BOX, [half, 0.002, half], [pose.pos[0], y, pose.pos[2]],
                  rgba=COLORS["wall"], emission=0.1)

    def _sleeve(self, scn, z_view_min: float) -> None:
        ex = self.exit
        hw = 0.5 * self.H_vis
        r = ROLLER_RADIUS
        depth = min(self.sleeve_depth, max(0.0, ex[2] - z_view_min) + 2 * r)
        box, cyl = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
        yb = ex[1] + 0.5 * self.W + 0.008
        self._add(scn, box, [hw + 2 * r + 0.012, 0.004, 0.5 * depth], [ex[0], yb, ex[2] - 0.5 * depth],
                  rgba=COLORS["plate"])
        for sgn in (-1.0, 1.0):
            self._add(scn, box, [0.003, 0.5 * self.W + 0.004, 0.5 * depth],
                      [ex[0] + sgn * (hw + 2 * r + 0.003), ex[1], ex[2] - 0.5 * depth], rgba=COLORS["rail"])
        # rollers: cylinders across the strip's width (axis along y), tangent to the drawn rod
        rot = np.array([1, 0, 0, 0, 0, -1, 0, 1, 0], dtype=float)   # local z -> world y
        n = int(depth / ROLLER_PITCH)
        for k in range(n):
            z = ex[2] - r - k * ROLLER_PITCH
            for sgn in (-1.0, 1.0):
                self._add(scn, cyl, [r, 0.5 * self.W + 0.002, 0], [ex[0] + sgn * (hw + r), ex[1], z], rot,
                          rgba=COLORS["roller"])

    def _disks(self, scn) -> None:
        """The tip mass as the rig's pair of disks clamped on the strip, seen face on."""
        tip = self.tip
        R = self.d.xmat[self.built.tip_body].reshape(3, 3)
        rot = np.array([1, 0, 0, 0, 0, -1, 0, 1, 0], dtype=float)   # axis along world y (the strip's width)
        cyl = mujoco.mjtGeom.mjGEOM_CYLINDER
        t = 0.003
        for sgn in (1.0, -1.0):
            c = tip + np.array([0.0, sgn * (0.5 * self.W + t), 0.0])
            self._add(scn, cyl, [self.disk_radius, t, 0], c, rot, rgba=COLORS["disk"])
        # the clamp bolt, off centre along the tip tangent so the disks' rotation reads
        bolt = tip - np.array([0.0, 0.5 * self.W + 2 * t + 0.001, 0.0]) + 0.45 * self.disk_radius * R[:, 2]
        self._add(scn, cyl, [0.2 * self.disk_radius, 0.001, 0], bolt, rot, rgba=COLORS["bolt"])
        self._add(scn, cyl, [0.2 * self.disk_radius, 0.001, 0],
                  bolt - 0.9 * self.disk_radius * R[:, 2], rot, rgba=COLORS["bolt"])

    def render(self, trace: Optional[np.ndarray] = None, trace_rgba=None, trace_radius: float = 0.002,
               ghost: Optional[np.ndarray] = None, ghost_radius: Optional[float] = None,
               out: Optional[np.ndarray] = None) -> np.ndarray:
        """Render the posed copy with its decorations; ``trace`` and ``ghost`` are (n, 3) world points [m]."""
        r = self.renderer
        r.update_scene(self.d, camera=self.cam, scene_option=self.opt)
        scn = r.scene
        self._wall(scn)
        pose = self.camera_pose()
        half_h = abs(self.exit[1] - pose.pos[1]) * math.tan(math.radians(pose.fovy) / 2.0)
        self._sleeve(scn, pose.pos[2] - half_h)
        self._disks(scn)
        front = -(0.5 * self.W + 0.012)       # drawn in front of the disks, toward the camera
        if trace is not None and len(trace) >= 2:
            pts = trace + np.array([0.0, front, 0.0])
            self._segments(scn, pts, trace_radius, COLORS["trace"] if trace_rgba is None else trace_rgba, 0.6,
                           TRACE_GEOM)
        if ghost is not None and len(ghost) >= 2:
            gr = ghost_radius if ghost_radius is not None else 1.1 * self.H_vis
            pts = ghost + np.array([0.0, -(0.5 * self.W + 0.004), 0.0])
            # cylinders, not capsules: overlapping translucent caps would dot the band at every joint
            self._segments(scn, pts, gr, COLORS["ghost"], 0.4, mujoco.mjtGeom.mjGEOM_CYLINDER)
        return r.render(out=out)

    def close(self) -> None:
        self.renderer.close()
