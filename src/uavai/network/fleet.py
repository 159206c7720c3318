"""A fleet of K UAVs: how many there are and where each one starts and ends (docs/fleet.md).

The paper flies one UAV (§2) and ends on swarms (§4). A scenario file may say how many UAVs fly it
and from which depots, in an optional ``fleet`` section::

    "fleet": {"uavs": 3}                                        # three UAVs at the scenario's depot
    "fleet": {"depots": [{"x": 500, "y": 500}, {"x": 1500, "y": 1500}]}   # one depot each

Without the section a file means what it always meant: one UAV, at ``depot``. UAV k starts at its
depot and returns to the same depot. Every UAV has the scenario's ``uav`` parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uavai.errors import ScenarioError

#: Most UAVs a fleet may have (a typo such as 1e6 UAVs would otherwise exhaust memory in the solvers).
MAX_UAVS = 64


@dataclass(frozen=True, eq=False)
class Fleet:
    """K UAVs; ``depots`` (K, 2) metres, row k the depot of UAV k (start and end of its route)."""

    depots: np.ndarray

    def __post_init__(self) -> None:
        depots = np.asarray(self.depots, dtype=float)
        if depots.ndim != 2 or depots.shape[1] != 2 or not 1 <= len(depots) <= MAX_UAVS:
            raise ScenarioError(f"fleet: expected 1..{MAX_UAVS} depots (x, y), got shape {depots.shape}")
        if not np.isfinite(depots).all():
            raise ScenarioError("fleet: depot coordinates must be finite numbers")
        object.__setattr__(self, "depots", depots)

    @classmethod
    def shared(cls, depot: np.ndarray, uavs: int = 1) -> Fleet:
        """``uavs`` UAVs that all start and end at ``depot``."""
        if isinstance(uavs, bool) or not isinstance(uavs, int | np.integer) or not 1 <= uavs <= MAX_UAVS:
            raise ScenarioError(f"uavs: expected an integer in 1..{MAX_UAVS}, got {uavs!r}")
        return cls(np.tile(np.asarray(depot, dtype=float).reshape(1, 2), (int(uavs), 1)))

    @property
    def k(self) -> int:
        """Number of UAVs."""
        return len(self.depots)

    @property
    def shared_depot(self) -> bool:
        """True when every UAV has the same depot."""
        return bool(np.all(self.depots == self.depots[0]))

    def with_uavs(self, uavs: int) -> Fleet:
        """The same fleet resized to ``uavs`` UAVs (all at the first depot unless the size is unchanged)."""
        if uavs == self.k:
            return self
        if not self.shared_depot:
            raise ScenarioError(f"uavs: the file gives {self.k} depots (one per UAV); --uavs {uavs} "
                                "cannot resize a fleet with its own depots")
        return Fleet.shared(self.depots[0], uavs)

    def to_dict(self, scenario_depot: np.ndarray) -> dict[str, Any] | None:
        """The file's ``fleet`` section (None for the one UAV at the scenario's depot, the default)."""
        if self.shared_depot and np.array_equal(self.depots[0], np.asarray(scenario_depot, dtype=float)):
            return None if self.k == 1 else {"uavs": self.k}
        return {"uavs": self.k, "depots": [{"x": float(x), "y": float(y)} for x, y in self.depots]}


def fleet_from_dict(section: Any, depot: np.ndarray, width_m: float, height_m: float,
                    source: str = "scenario") -> Fleet:
    """The fleet of a file's ``fleet`` section (already checked by the JSON Schema), or one UAV at
    ``depot`` when ``section`` is None. Depots must lie in the area and agree with ``uavs``."""
    if section is None:
        return Fleet.shared(depot, 1)
    depots = section.get("depots")
    uavs = section.get("uavs")
    if depots is None:
        return Fleet.shared(depot, 1 if uavs is None else int(uavs))
    if uavs is not None and int(uavs) != len(depots):
        raise ScenarioError(f"{source}: fleet.uavs: {uavs} disagrees with the {len(depots)} depots of "
                            "fleet.depots (one per UAV); give one of them")
    xy = np.zeros((len(depots), 2))
    for k, d in enumerate(depots):
        for j, (axis, size) in enumerate((("x", width_m), ("y", height_m))):
            value = float(d[axis])
            if not 0.0 <= value <= size:
                raise ScenarioError(f"{source}: fleet.depots[{k}].{axis}: expected a number in "
                                    f"[0, {size:g}], got {d[axis]!r}")
            xy[k, j] = value
    return Fleet(xy)


__all__ = ["MAX_UAVS", "Fleet", "fleet_from_dict"]
