"""Heads-up text drawn into rendered frames (numpy RGB arrays), and captions of strobe panels.

Lines are rasterised with Pillow's FreeType text (DejaVu Sans from matplotlib's data) into alpha masks,
cached by their text (the lines that do not change from frame to frame cost nothing after the first),
and blended over a translucent panel in the top-left corner.
"""
from __future__ import annotations

import os
import unicodedata
from functools import lru_cache
from typing import Sequence

import numpy as np

__all__ = ["HUD", "text_mask", "draw_text", "panel_size"]

#: Panel colour and opacity, text colour (RGB 0-255).
PANEL_RGB = np.array([255, 255, 255], dtype=np.float32)
PANEL_ALPHA = 0.72
TEXT_RGB = np.array([20, 22, 28], dtype=np.float32)


@lru_cache(maxsize=8)
def _font(size_px: int):
    import matplotlib
    from PIL import ImageFont

    path = os.path.join(matplotlib.get_data_path(), "fonts", "ttf", "DejaVuSans.ttf")
    return ImageFont.truetype(path, size_px)


@lru_cache(maxsize=512)
def _cluster_mask(cluster: str, size_px: int) -> tuple:
    """(coverage mask, advance [px]) of one character with its combining marks."""
    from PIL import Image, ImageDraw

    font = _font(size_px)
    asc, desc = font.getmetrics()
    adv = font.getlength(cluster)
    w = max(1, int(np.ceil(adv)) + 4)
    im = Image.new("L", (w, asc + desc))
    ImageDraw.Draw(im).text((1, 0), cluster, font=font, fill=255)
    return np.asarray(im, dtype=np.float32) / 255.0, adv


def _clusters(text: str) -> list:
    out = []
    for ch in text:
        if out and unicodedata.combining(ch):
            out[-1] += ch
        else:
            out.append(ch)
    return out


@lru_cache(maxsize=256)
def text_mask(text: str, size_px: int) -> np.ndarray:
    """Coverage mask (float32 in [0, 1], height x width) of one line of text.

    Composed from cached per-character masks placed at their advances (the digits of DejaVu Sans share
    one advance, so the changing numbers of a HUD cost a few array copies, not a text layout per frame).
    """
    parts = [_cluster_mask(c, size_px) for c in _clusters(text)]
    h = parts[0][0].shape[0] if parts else 1
    width = int(np.ceil(sum(a for _, a in parts))) + 6
    out = np.zeros((h, width), dtype=np.float32)
    x = 0.0
    for m, adv in parts:
        c0 = int(round(x))
        c1 = min(width, c0 + m.shape[1])
        np.maximum(out[:, c0:c1], m[:, :c1 - c0], out=out[:, c0:c1])
        x += adv
    return out


def panel_size(lines: Sequence[str], size_px: int) -> tuple:
    """(width, height) [px] of the panel :func:`draw_text` draws for ``lines``."""
    masks = [text_mask(s, size_px) for s in lines if s]
    if not masks:
        return 0, 0
    pad = max(2, size_px // 3)
    return max(m.shape[1] for m in masks) + 2 * pad, masks[0].shape[0] * len(masks) + 2 * pad


def draw_text(frame: np.ndarray, lines: Sequence[str], x: int, y: int, size_px: int, panel: bool = True,
              rgb: np.ndarray = TEXT_RGB) -> None:
    """Draw ``lines`` into ``frame`` (H x W x 3 uint8, in place) with the top-left corner at (x, y) [px]."""
    masks = [text_mask(s, size_px) for s in lines if s]
    if not masks:
        return
    pad = max(2, size_px // 3)
    lh = masks[0].shape[0]
    w = max(m.shape[1] for m in masks) + 2 * pad
    h = lh * len(masks) + 2 * pad
    H, W = frame.shape[:2]
    x1, y1 = min(W, x + w), min(H, y + h)
    if x1 <= x or y1 <= y:
        return
    cover = np.zeros((y1 - y, x1 - x), dtype=np.float32)
    for k, m in enumerate(masks):
        r0, c0 = pad + k * lh, pad
        r1, c1 = min(cover.shape[0], r0 + m.shape[0]), min(cover.shape[1], c0 + m.shape[1])
        if r1 > r0 and c1 > c0:
            np.maximum(cover[r0:r1, c0:c1], m[:r1 - r0, :c1 - c0], out=cover[r0:r1, c0:c1])
    # panel then text in one pass: out = frame k + d, k = (1 - a_p)(1 - c), d = a_p (1 - c) P + c T
    pa = PANEL_ALPHA if panel else 0.0
    keep = 1.0 - cover
    k = (1.0 - pa) * keep
    pk = pa * keep
    region = frame[y:y1, x:x1]
    for c in range(3):       # per channel: broadcasting over a last axis of 3 is numpy's slow path
        ch = region[..., c]
        ch[...] = ch * k + (pk * float(PANEL_RGB[c]) + cover * float(rgb[c]))


class HUD:
    """Heads-up data in the top-left corner of every frame; the text size follows the frame height, and
    frames under 400 x 300 px get the compact set of lines."""

    def __init__(self, width: int, height: int):
        self.width = width
        self.size = max(8, int(round(height / 34)))
        self.margin = max(3, height // 60)
        self.compact = width < 400 or height < 300

    def reserve(self, lines: Sequence[str]) -> float:
        """Fraction of the frame width the panel of ``lines`` covers, with its margins [-]."""
        w, _ = panel_size(lines, self.size)
        return min(0.7, (w + 2 * self.margin) / self.width)

    def draw(self, frame: np.ndarray, lines: Sequence[str]) -> None:
        draw_text(frame, lines, self.margin, self.margin, self.size)
