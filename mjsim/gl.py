"""The OpenGL back end for off-screen rendering: EGL by default, OSMesa as the fallback.

MuJoCo (and PyOpenGL under it) fixes its back end from ``MUJOCO_GL`` when it is first imported, so the
choice has to be made before that import: :func:`select_backend` tries each candidate in a short
subprocess (an import and a 16x16 context, about a second) and sets ``MUJOCO_GL`` to the first that
works. Where mujoco is already imported the back end it was imported with is checked in-process instead.
"""
from __future__ import annotations

import os
import subprocess
import sys
from typing import Optional, Sequence

__all__ = ["BACKENDS", "RenderingUnavailable", "probe", "select_backend"]

#: Back ends tried, in order, when neither ``--gl`` nor ``MUJOCO_GL`` names one.
BACKENDS = ("egl", "osmesa")

#: What to install for each back end (Debian/Ubuntu package names).
INSTALL_HINT = "install libegl1 and libegl-mesa0 (EGL) or libosmesa6 (OSMesa)"

_PROBE = ("import mujoco\n"
          "c = mujoco.GLContext(16, 16)\n"
          "c.make_current()\n"
          "c.free()\n")


class RenderingUnavailable(RuntimeError):
    """No OpenGL back end could make an off-screen context."""


def probe(backend: str, timeout: float = 120.0) -> Optional[str]:
    """None if ``MUJOCO_GL=backend`` makes an off-screen context, else the reason (one line)."""
    env = dict(os.environ, MUJOCO_GL=backend)
    try:
        r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"no context within {timeout:.0f} s"
    if r.returncode == 0:
        return None
    # the failure's own last line, not a destructor's complaint that Python prints after it
    err = r.stderr.split("Exception ignored in")[0]
    lines = [ln.strip() for ln in err.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {r.returncode}"


def _in_process_reason() -> Optional[str]:
    """None if the already imported mujoco can make a context, else the reason."""
    try:
        import mujoco
        c = mujoco.GLContext(16, 16)
        c.make_current()
        c.free()
    except Exception as e:  # any failure here is the environment's, reported as one line
        return f"{type(e).__name__}: {e}".splitlines()[0]
    return None


def select_backend(requested: str = "auto", candidates: Sequence[str] = BACKENDS) -> str:
    """Choose the back end, set ``MUJOCO_GL`` to it and return its name.

    Parameters
    ----------
    requested : str
        'auto': ``MUJOCO_GL`` if set, else the first of ``candidates`` that works; or one back end name,
        used alone.
    candidates : sequence of str
        Back ends tried in order by 'auto' when ``MUJOCO_GL`` is unset.

    Raises
    ------
    RenderingUnavailable
        With one line naming every back end tried and why it failed.
    """
    if "mujoco" in sys.modules:
        current = os.environ.get("MUJOCO_GL", "default")
        if requested not in ("auto", current):
            raise RenderingUnavailable(f"off-screen rendering is unavailable with MUJOCO_GL={requested}: mujoco "
                                       f"was already imported with MUJOCO_GL={current} in this process")
        why = _in_process_reason()
        if why is not None:
            raise RenderingUnavailable(f"off-screen rendering is unavailable with MUJOCO_GL={current} ({why}); "
                                       + INSTALL_HINT)
        return current
    if requested != "auto":
        tries = [requested]
    elif os.environ.get("MUJOCO_GL"):
        tries = [os.environ["MUJOCO_GL"]]
    else:
        tries = list(candidates)
    reasons = []
    for b in tries:
        why = probe(b)
        if why is None:
            os.environ["MUJOCO_GL"] = b
            return b
        reasons.append(f"MUJOCO_GL={b}: {why}")
    raise RenderingUnavailable("off-screen rendering is unavailable (" + "; ".join(reasons) + "); " + INSTALL_HINT)
