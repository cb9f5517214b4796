"""One run's time histories: the history variables (names, units) and :class:`Response`.

The kernel writes a history row per record sample: the state (:data:`quakedrive.model.
STATE_NAMES`), then the aux entries of :data:`quakedrive.kernel.HIST_AUX`; this module names
those columns once (:data:`HISTORY_VARIABLES`), and :class:`Response` (what
:func:`quakedrive.simulation.simulate` returns) reads them by name.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from quakedrive import kernel as K
from quakedrive.model import STATE_NAMES
from quakedrive.motion import RoadMotion
from quakedrive.vehicle import Vehicle

if TYPE_CHECKING:  # pandas only where a table is built (to_frame)
    import pandas as pd

_AUX_NAMES = (
    ("delta", "rad"),
    ("beta_11", "rad"),
    ("beta_12", "rad"),
    ("beta_21", "rad"),
    ("beta_22", "rad"),
    ("W_11", "n"),
    ("W_12", "n"),
    ("W_21", "n"),
    ("W_22", "n"),
    ("Fy_11", "n"),
    ("Fy_12", "n"),
    ("Fy_21", "n"),
    ("Fy_22", "n"),
    ("a_lt", "m_s2"),
    ("a_tr", "m_s2"),
    ("phi", "rad"),
    ("theta", "rad"),
    ("body_slip", "rad"),
    ("Fx_11", "n"),
    ("Fx_12", "n"),
    ("Fx_21", "n"),
    ("Fx_22", "n"),
    ("slip_11", "ratio"),
    ("slip_12", "ratio"),
    ("slip_21", "ratio"),
    ("slip_22", "ratio"),
    ("brake_demand", "m_s2"),
)
_STATE_UNITS = (
    *("m_s", "m_s", "rad_s", "rad", "m", "m", "m", "m_s", "m", "m_s", "rad", "rad_s"),
    "rad_times_s",  # driver_z: the integral of the near-point angle [rad s] (docs/driver.md D3)
    "rad",  # steering_wheel: the steering-wheel angle delta_sw [rad] (D5)
)
#: history variables (name, unit) in the kernel's column order
HISTORY_VARIABLES = tuple(zip(STATE_NAMES, _STATE_UNITS, strict=True)) + _AUX_NAMES
assert len(HISTORY_VARIABLES) == K.NHIST


@dataclass
class Response:
    """One run: time histories (attributes), events and summary.

    Attributes
    ----------
    t : ndarray
        Time [s] of each history row (the record's samples up to the end or the spin-out).
    motion : RoadMotion
        The motion as applied (before ``scale``).
    vehicle : Vehicle
    speed_kmh, scale : float
    status, message : str
    events : list of dict
        ``{"type", "time_s", "tyre"}``, first occurrence per type and tyre.

    Every history variable is an attribute (ndarray): ``u, v`` [m/s], ``r`` [rad/s], ``psi``
    [rad], ``X, Y`` [m], ``zeta1, zeta2`` [m], ``zeta1_dot, zeta2_dot`` [m/s], ``delta`` [rad]
    (17), ``beta_11..beta_22`` [rad] (18), ``W_11..W_22`` [N] (15), ``Fy_11..Fy_22`` [N],
    ``a_lt, a_tr`` [m/s2] (21), ``phi``, ``theta`` [rad] (3), (5), ``body_slip`` [rad] (19a),
    ``driver_z`` [rad s] and ``steering_wheel`` [rad] (the driver, docs/driver.md; 0 without one).
    ``Fx_11..Fx_22`` [N], ``slip_11..slip_22`` [-] (the slip ratio of eq. 10 that delivers
    Fx: D12 under braking, else the vehicle's ``slip_ratio``), ``brake_demand`` [m/s2] (D10).
    """

    t: np.ndarray
    motion: RoadMotion
    vehicle: Vehicle
    speed_kmh: float
    scale: float
    history: np.ndarray = field(repr=False)
    _summary: dict = field(repr=False)

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_") or name in ("history", "t"):
            raise AttributeError(name)
        for i, (var, _) in enumerate(HISTORY_VARIABLES):
            if var == name:
                return self.history[:, i]
        raise AttributeError(f"Response has no history variable {name!r}")

    @property
    def status(self) -> str:
        return self._summary["status"]

    @property
    def message(self) -> str:
        return self._summary["message"]

    @property
    def events(self) -> list[dict]:
        return json.loads(self._summary["events"])

    def summary(self) -> dict:
        """The summary columns of docs/ARCHITECTURE.md (the same as a simulate_batch row)."""
        return dict(self._summary)

    def to_frame(self) -> pd.DataFrame:
        """The time histories, one column per variable with its unit (``t_s``, ``v_m_s``...)."""
        data = {"t_s": self.t}
        for i, (var, unit) in enumerate(HISTORY_VARIABLES):
            data[f"{var}_{unit}"] = self.history[:, i]
        import pandas as pd  # here: a summary-only run never needs it

        return pd.DataFrame(data)
