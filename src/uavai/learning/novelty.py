"""How foreign a scenario is to a model: the share of novel hotspots and the training area.

A hotspot is *novel* when it is not a letter of the model's dictionary at the place it had in training
(:meth:`uavai.learning.world_model.WorldModel.known`). The paper's test scenarios are half novel at
N = 100 (50 training + 50 new hotspots, paper §4); a scenario with more than
:data:`NOVEL_WARN_SHARE` novel hotspots, or on another area than the training map's, is outside what
the paper evaluates, and the CLI says so in one warning line (docs/scenario.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from uavai.learning.model_io import ModelBundle

#: Warn when more than this share of a scenario's hotspots are novel (our choice: the paper's own
#: test scenarios are at most half novel, 50 of 100 at N = 100).
NOVEL_WARN_SHARE = 0.5


@dataclass(frozen=True)
class Novelty:
    """Novel hotspots of a scenario for a model, and the model's training area (m)."""

    n_hotspots: int
    n_novel: int
    training_area: tuple[float, float]
    area: tuple[float, float]

    @property
    def novel_share(self) -> float:
        return self.n_novel / self.n_hotspots if self.n_hotspots else 0.0

    @property
    def other_area(self) -> bool:
        return not np.allclose(self.training_area, self.area, rtol=1e-9, atol=1e-6)

    def warning(self) -> str | None:
        """One line saying why the model is used outside its training map, or None."""
        parts = []
        if self.novel_share > NOVEL_WARN_SHARE:
            parts.append(f"{self.n_novel} of {self.n_hotspots} hotspots ({100 * self.novel_share:.0f} %)"
                         f" are novel to the model (more than {100 * NOVEL_WARN_SHARE:.0f} %)")
        if self.other_area:
            parts.append(f"the scenario's area {self.area[0]:g} x {self.area[1]:g} m is not the training"
                         f" map's {self.training_area[0]:g} x {self.training_area[1]:g} m")
        if not parts:
            return None
        return "; ".join(parts) + ": the model was not trained for such a scenario (docs/scenario.md)"


def training_area(bundle: ModelBundle) -> tuple[float, float]:
    """(width, height) in metres of the area the model was trained on (from the file's header)."""
    recorded = bundle.meta.get("training_map")
    if isinstance(recorded, dict) and "width_m" in recorded:
        return float(recorded["width_m"]), float(recorded["height_m"])
    demos = bundle.world.meta.get("demonstrations", {}) if isinstance(bundle.world.meta, dict) else {}
    scenario = demos.get("scenario", {}) if isinstance(demos, dict) else {}
    from uavai.params import ScenarioParams

    default = ScenarioParams()
    return (float(scenario.get("width_m", default.width_m)),
            float(scenario.get("height_m", default.height_m)))


def novelty(bundle: ModelBundle, ids: Sequence[str], centres: np.ndarray,
            area: tuple[float, float]) -> Novelty:
    """The :class:`Novelty` of hotspots ``ids`` at ``centres`` on an area ``(width, height)``."""
    known = bundle.world.known(list(ids), np.asarray(centres, dtype=float).reshape(-1, 2))
    return Novelty(len(ids), int((~known).sum()), training_area(bundle), (float(area[0]), float(area[1])))


__all__ = ["NOVEL_WARN_SHARE", "Novelty", "novelty", "training_area"]
