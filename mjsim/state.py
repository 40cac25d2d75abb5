"""Saving and loading a MuJoCo run's full state, and its engine-neutral :class:`~reduced.engine.EngineState`.

A state file is ``NAME.npz`` (MuJoCo's integration state) plus ``NAME.json`` (the parameters, the model
settings and ell0 that rebuild the same model, the clock and the drive phase). Loading checks it and
names the file when it is missing, unreadable or not such a state.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Optional

import numpy as np

from reduced.engine import EngineState
from reduced.io import write_json
from reduced.parameters import SystemParameters
from .builder import GuideSettings, ModelSettings, build_model
from .simulation import Simulation

__all__ = ["engine_state", "save_state", "load_state", "load_engine_state"]


def _payload(sim: Simulation) -> dict:
    """What is needed to rebuild ``sim``'s model and put it back in its state (in memory)."""
    return {"state": sim.get_state(), "params": sim.p, "settings": sim.built.settings, "ell0": sim.built.ell0,
            "phase": sim.phase, "time": sim.d.time}


def engine_state(sim: Simulation, origin: Optional[dict] = None) -> EngineState:
    """The engine-neutral :class:`~reduced.engine.EngineState` of ``sim`` (call after ``mj_forward``)."""
    o = sim.observe_tip()
    t = float(sim.d.time)
    return EngineState("mujoco", t, float((sim.omega * t + sim.phase) % (2 * math.pi)), o["x_tip"], o["y_tip"],
                       o["vx_tip"], o["vy_tip"], sim.p, payload=_payload(sim), origin=dict(origin or {}))


def save_state(sim_or_state, path) -> Path:
    """Save the full integration state of a :class:`Simulation` (or a MuJoCo
    :class:`~reduced.engine.EngineState`) with what is needed to rebuild its model (.npz + .json)."""
    pl = sim_or_state.payload if isinstance(sim_or_state, EngineState) else _payload(sim_or_state)
    path = Path(path).with_suffix(".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    np.savez(tmp, state=pl["state"])
    os.replace(tmp, path)
    meta = {"params": pl["params"].to_dict(), "settings": _settings_dict(pl["settings"]), "ell0": pl["ell0"],
            "phase": pl["phase"], "time": pl["time"]}
    if isinstance(sim_or_state, EngineState):
        meta["origin"] = sim_or_state.origin
    write_json(path.with_suffix(".json"), meta)
    return path


def load_state(path) -> dict:
    """Read a file written by :func:`save_state`: dict with ``state``, ``params``, ``settings``, ``ell0``,
    ``phase``, ``time`` (and ``file``). Raises ValueError naming the file when it is missing, unreadable
    or not such a state."""
    path = Path(path).with_suffix(".npz")
    try:
        meta = json.loads(path.with_suffix(".json").read_text())
        with np.load(path) as z:
            meta["state"] = np.asarray(z["state"], dtype=float)
        meta["params"] = SystemParameters.from_dict(meta["params"])
        g = meta["settings"].pop("guide")
        g = GuideSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in g.items()})
        meta["settings"] = ModelSettings(**meta["settings"], guide=g)
        meta["ell0"] = float(meta["ell0"])
        meta["phase"] = float(meta["phase"])
        meta["time"] = float(meta["time"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError, EOFError) as e:
        raise ValueError(f"start = {str(path)!r} is not a readable saved state (.npz + .json written by "
                         f"save_state): {type(e).__name__}: {e}") from None
    meta["file"] = str(path)
    return meta


def load_engine_state(path) -> EngineState:
    """A saved state file as an :class:`~reduced.engine.EngineState` (rebuilds the model once to read
    the tip)."""
    saved = load_state(path)
    built = build_model(saved["params"], saved["settings"], ell=saved["ell0"])
    sim = Simulation(built, 0.0)
    try:
        sim.set_state(saved["state"])
    except Exception as e:   # a state vector of the wrong size
        raise ValueError(f"start = {str(path)!r}: the saved state does not fit its own model ({e})") from None
    sim.phase = saved["phase"]
    st = engine_state(sim, origin={"start": "saved", "file": str(path)})
    return dataclasses.replace(st, payload={**st.payload, "time": saved["time"], "file": str(path)})


def _settings_dict(st: ModelSettings) -> dict:
    return st.to_dict()
