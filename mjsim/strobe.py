"""Stroboscopic photos: frames of one or more drive periods superimposed, with the tip's path traced.

Like the paper's superimposed photo sequences (its Figs. 1 and 2): ``exposures`` frames per period over
the last ``periods`` periods of a run are rendered against the light wall and blended by their per-pixel
minimum (a multiple exposure on a light background keeps every dark rod), with the whole window's tip
path drawn in every exposure (in front of the rod, so the minimum keeps it green). A gallery renders one
such panel per frequency with one shared camera, so the self-tuned height reads across the panels.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Optional, Sequence

import numpy as np

from .overlay import draw_text, panel_size
from .render import FrameMaker, Recording, RenderSettings, auto_camera, record_run

__all__ = ["strobe_offsets", "record_strobe", "strobe_image", "gallery_image", "write_png"]

#: Fraction of the panel height the gallery's shared camera leaves free at the top for the caption.
CAPTION_RESERVE = 0.14


def strobe_offsets(duration: float, period: float, periods: int, exposures: int) -> np.ndarray:
    """Exposure times after the start [s]: ``exposures`` per period over the last ``periods`` periods."""
    if not (isinstance(periods, int) and periods >= 1):
        raise ValueError(f"periods = {periods!r} must be an integer >= 1")
    if not (isinstance(exposures, int) and 2 <= exposures <= 200):
        raise ValueError(f"exposures = {exposures!r} must be an integer in [2, 200]")
    if periods * period > duration + 1e-9:
        raise ValueError(f"periods = {periods} drive periods ({periods * period:.3g} s) do not fit in "
                         f"duration = {duration:.3g} s")
    start = duration - periods * period
    n = periods * exposures
    return start + np.arange(n) * (period / exposures)


def record_strobe(params, duration: float, start=None, *, periods: int = 1, exposures: int = 12,
                  n_segments: int = 80, timestep: float = 1e-4, settings=None, ghost: Optional[str] = None,
                  progress: bool = False) -> Recording:
    """A run recorded at the exposure times of its last ``periods`` periods (:func:`record_run`)."""
    offs = strobe_offsets(duration, params.period, periods, exposures)
    rec = record_run(params, duration, start, frame_offsets=offs, n_segments=n_segments, timestep=timestep,
                     settings=settings, ghost=ghost, progress=progress)
    rec.info.update({"periods": periods, "exposures": exposures, "window": (float(offs[0]), float(offs[-1]))})
    return rec


def _window(rec: Recording):
    if len(rec.frame_t) == 0:
        return None
    return float(rec.frame_t[0]), float(rec.frame_t[-1])


def strobe_image(rec: Recording, settings: RenderSettings, camera_pos=None, camera_fovy=None,
                 caption: Optional[Sequence[str]] = None) -> np.ndarray:
    """The superimposed exposures of ``rec`` (H x W x 3 uint8), with the trace and heads-up text.

    With ``settings.camera == 'auto'`` and no ``camera_pos`` the camera frames the exposure window.
    """
    win = _window(rec)
    if win is None:
        raise ValueError("the run ended before the strobe window: no exposures recorded "
                         f"({rec.result.outcome}: {rec.result.message})")
    if caption is None and settings.hud:
        caption = strobe_caption(rec, short=settings.width < 400 or settings.height < 300)
    size = max(8, int(round(settings.height / 34)))
    if settings.camera == "auto" and camera_pos is None:
        w, _ = panel_size(caption or [], size)
        camera_pos, camera_fovy = auto_camera(rec, settings, *win,
                                              left_reserve=min(0.7, (w + 2 * max(3, settings.height // 60))
                                                               / settings.width) if w else 0.0)
    fm = FrameMaker(rec, settings, camera_pos, camera_fovy)
    rec.info["camera_pose"] = fm.camera_pose().to_dict()
    out = None
    try:
        for k in range(len(rec.frame_t)):
            img = fm.frame(k, trace_from=win[0], trace_to=win[1], fade=False, hud=False)
            out = img.copy() if out is None else np.minimum(out, img, out=out)
    finally:
        fm.close()
    if caption:
        draw_text(out, caption, max(3, settings.height // 60), max(3, settings.height // 60), size)
    return out


def strobe_caption(rec: Recording, short: bool = False) -> list:
    r = rec.result
    p = r.params
    a, b = _window(rec)
    ev = "" if r.t_event is None else f" at {r.t_event - rec.t0:.2f} s"
    head = f"f\u0304 = {p.freq:.2f} Hz   \u016b_g = {p.u_amp * 1e3:.2f} mm"
    ell = r.ell[(r.t >= a - 1e-9) & (r.t <= b + 1e-9)]
    ell_line = f"\u2113 = {ell.min():.3f}\u2013{ell.max():.3f} m" if ell.size else ""
    if short:
        return [head, ell_line, f"MuJoCo: {r.outcome}{ev}"]
    n = len(rec.frame_t)
    lines = [head, f"t = {a - rec.t0:.2f}\u2013{b - rec.t0:.2f} s, {n} exposures", ell_line,
             f"MuJoCo N = {getattr(r, 'metadata', {}).get('n_segments', rec.info.get('n_segments'))}: {r.outcome}{ev}"]
    if rec.ghost is not None:
        lines.append(f"reduced (orange): {rec.ghost.outcome}")
    return lines


def gallery_image(recs: Sequence[Recording], settings: RenderSettings, separator: int = 3) -> np.ndarray:
    """One strobe panel per recording side by side, all through one camera framing every window."""
    wins = [_window(r) for r in recs]
    if any(w is None for w in wins):
        bad = [f"{r.result.params.freq:g} Hz ({r.result.outcome})" for r, w in zip(recs, wins) if w is None]
        raise ValueError("no exposures recorded at " + ", ".join(bad) + ": the run ended before its strobe window")
    pos = fovy = None
    if settings.camera == "auto":
        pos, fovy = auto_camera(recs[0], settings, min(w[0] for w in wins), max(w[1] for w in wins),
                                recordings=list(recs), top_reserve=CAPTION_RESERVE if settings.hud else 0.0)
    panels = []
    for r in recs:
        cap = strobe_caption(r, short=True) if settings.hud else []
        panels.append(strobe_image(r, replace(settings, hud=False), pos, fovy, caption=cap))
    sep = np.full((settings.height, separator, 3), 255, dtype=np.uint8)
    row = []
    for i, p in enumerate(panels):
        if i:
            row.append(sep)
        row.append(p)
    return np.concatenate(row, axis=1)


def write_png(img: np.ndarray, path) -> None:
    """Write an RGB image as PNG (optimised: the README's images stay small)."""
    from PIL import Image

    Image.fromarray(img).save(str(path), optimize=True)
