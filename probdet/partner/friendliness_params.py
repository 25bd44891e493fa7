"""Parameters of the paper's friendliness space map (eqs. 1-5, :mod:`probdet.partner.friendliness`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from probdet.partner.sensor_functions import PerFunction, check_field, is_finite_number

__all__ = ["PaperMapParams"]


@dataclass(frozen=True, slots=True)
class PaperMapParams:
    """The paper's friendliness space map (eqs. 1-5).

    ``damping_per_s`` are the d_k of eq. 1, ``comfort_damping_per_s`` d_C of eq. 4, ``W_L`` and
    ``W_C`` the weights of eq. 5 (the paper makes W_C > W_L). A band belongs to a function's
    effective area when the function covers at least ``band_cover_fraction`` of its radial
    extent, which reproduces Table 1 from the ranges of Sec. 2.1.2. A touch marks the intimate
    cells within ``tactile_half_width_rad`` of the touched sensor (Fig. 2, case 1).
    """

    damping_per_s: PerFunction = field(
        default_factory=lambda: PerFunction(tactile=0.3, speech=0.5, sound=0.5, face=0.2)
    )
    comfort_damping_per_s: float = 0.1
    W_L: float = 1.0
    W_C: float = 2.0
    nobody_threshold: float = 1.2
    tactile_half_width_rad: float = math.radians(45.0)
    band_cover_fraction: float = 0.5

    def __post_init__(self) -> None:
        check_field(bool(np.all(self.damping_per_s.array() > 0)), "damping_per_s", "every d_k must be > 0")
        check_field(
            is_finite_number(self.comfort_damping_per_s) and self.comfort_damping_per_s > 0,
            "comfort_damping_per_s",
            f"must be > 0, got {self.comfort_damping_per_s!r}",
        )
        check_field(is_finite_number(self.W_L) and self.W_L > 0, "W_L", f"must be > 0, got {self.W_L!r}")
        check_field(
            is_finite_number(self.W_C) and self.W_C > self.W_L,
            "W_C",
            f"must be > W_L = {self.W_L} (paper Sec. 2.2.4), got {self.W_C!r}",
        )
        check_field(is_finite_number(self.nobody_threshold), "nobody_threshold", "must be a finite number")
        check_field(
            is_finite_number(self.tactile_half_width_rad) and 0 < self.tactile_half_width_rad <= math.pi,
            "tactile_half_width_deg",
            "must be in (0, 180]",
        )
        check_field(
            is_finite_number(self.band_cover_fraction) and 0 < self.band_cover_fraction <= 1,
            "band_cover_fraction",
            "must be in (0, 1]",
        )
