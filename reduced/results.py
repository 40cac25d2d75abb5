"""One results type for both engines, shaped like scipy's ``OdeResult``.

A :class:`SimulationResult` holds the sample times ``t`` and one named array per observable, the
outcome (sustained / injected / ejected / diverged), a message, the parameters and metadata. It saves
to a compressed ``.npz`` (arrays) plus a ``.json`` sidecar (parameters, outcome, metadata), both standard
formats readable without this package.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .parameters import SystemParameters

__all__ = ["SimulationResult", "OUTCOMES", "OBSERVABLES"]

#: Possible outcomes of a run.
OUTCOMES = ("sustained", "injected", "ejected", "diverged")

#: Observables every engine fills (SI units): t [s], ell [m] external length, theta_tip [rad] tip rotation,
#: x_tip / y_tip [m] tip position relative to the sleeve exit, u_sleeve [m] sleeve displacement u_g.
OBSERVABLES = ("ell", "theta_tip", "x_tip", "y_tip", "u_sleeve")


@dataclass
class SimulationResult:
    """Time history of one run.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    ell, theta_tip, x_tip, y_tip, u_sleeve : ndarray, shape (n,)
        External length [m], tip rotation theta_L [rad], tip position relative to the sleeve exit [m],
        sleeve displacement u_g [m].
    extra : dict of ndarray
        Engine-specific observables on the same grid (e.g. ``vx_tip``, ``eshelby_from_moment``; MuJoCo adds the measured ``axial_contact_force``).
    outcome : str
        One of :data:`OUTCOMES`.
    message : str
        Human-readable reason for the outcome.
    t_event : float or None
        Time of injection / ejection / divergence [s], if any.
    params : SystemParameters
    engine : str
        ``'reduced'`` or ``'mujoco'``.
    metadata : dict
        Versions, time step, segment count, start used, ...
    final_state : reduced.engine.EngineState or None
        The state at the end of the run, to continue from (set by the engines' ``run``).
    """

    t: np.ndarray
    ell: np.ndarray
    theta_tip: np.ndarray
    x_tip: np.ndarray
    y_tip: np.ndarray
    u_sleeve: np.ndarray
    outcome: str
    message: str
    params: SystemParameters
    engine: str
    t_event: Optional[float] = None
    extra: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    final_state: Any = None

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ValueError(f"outcome = {self.outcome!r} is not one of {OUTCOMES}")

    @property
    def success(self) -> bool:
        """True when the rod stayed suspended for the whole run."""
        return self.outcome == "sustained"

    def arrays(self) -> dict:
        d = {"t": self.t}
        for name in OBSERVABLES:
            d[name] = getattr(self, name)
        d.update(self.extra)
        return d

    def header(self) -> dict:
        return {
            "engine": self.engine,
            "outcome": self.outcome,
            "message": self.message,
            "t_event": self.t_event,
            "params": self.params.to_dict(),
            "metadata": self.metadata,
            "extra_observables": sorted(self.extra),
            "final_state": None if self.final_state is None else self.final_state.header(),
        }

    def save(self, path: os.PathLike | str) -> Path:
        """Write ``path.npz`` (arrays) and ``path.json`` (everything else); returns the .npz path."""
        base = Path(path)
        if base.suffix in (".npz", ".json"):
            base = base.with_suffix("")
        base.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(base.with_suffix(".npz"), **self.arrays())
        base.with_suffix(".json").write_text(json.dumps(self.header(), indent=2, default=_json_default))
        return base.with_suffix(".npz")

    @classmethod
    def load(cls, path: os.PathLike | str) -> "SimulationResult":
        base = Path(path)
        if base.suffix in (".npz", ".json"):
            base = base.with_suffix("")
        head = json.loads(base.with_suffix(".json").read_text())
        with np.load(base.with_suffix(".npz")) as z:
            arrays = {k: z[k] for k in z.files}
        main = {name: arrays.pop(name) for name in ("t",) + OBSERVABLES}
        fs = head.get("final_state")
        if fs is not None:        # the engine-neutral part only (a MuJoCo payload lives in its state file)
            from .engine import EngineState
            fs = EngineState(**{**fs, "params": SystemParameters.from_dict(fs["params"])})
        return cls(**main, outcome=head["outcome"], message=head["message"],
                   params=SystemParameters.from_dict(head["params"]), engine=head["engine"],
                   t_event=head["t_event"], extra=arrays, metadata=head["metadata"], final_state=fs)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o)}")
