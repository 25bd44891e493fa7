"""Parameters of the per-person position filters that locate the partner (:mod:`probdet.partner.track`)."""

from __future__ import annotations

from dataclasses import dataclass, fields

from probdet.partner.sensor_functions import check_field, is_finite_number

__all__ = ["TrackingParams"]


@dataclass(frozen=True, slots=True)
class TrackingParams:
    """The per-person position filters that locate the partner (:mod:`probdet.partner.track`).

    People either stand or walk (an interacting multiple model). Standing, the feet drift by
    ``stand_speed_sigma_m_s`` per axis [m/s] (weight shifts); walking, the feet's velocity is
    an Ornstein-Uhlenbeck process of spread ``walk_speed_sigma_m_s`` [m/s] kept for
    ``walk_speed_tau_s`` [s]. A standing person starts walking at the rate ``start_walk_hz``
    and a walking one stops at ``stop_walk_hz`` [1/s]. The head, where faces are located,
    sways around the feet by ``sway_sigma_m`` per axis [m] over ``sway_tau_s`` [s].
    A face report joins the nearest track within the chi-square gate ``gate_chi2`` (2 degrees
    of freedom), else starts one with a feet-position spread of ``new_sigma_m`` [m]; a touch
    constrains the most likely toucher when its weight (probability within reach times the
    touched direction's likelihood) reaches ``min_touch_weight``; tracks whose position spread
    exceeds ``drop_sigma_m`` [m] are dropped.
    """

    stand_speed_sigma_m_s: float = 0.005
    walk_speed_sigma_m_s: float = 0.7
    walk_speed_tau_s: float = 2.0
    start_walk_hz: float = 0.1
    stop_walk_hz: float = 0.3
    sway_sigma_m: float = 0.025
    sway_tau_s: float = 1.5
    gate_chi2: float = 13.8
    new_sigma_m: float = 1.0
    min_touch_weight: float = 0.05
    drop_sigma_m: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            check_field(is_finite_number(v) and v > 0, f.name, f"must be a finite number > 0, got {v!r}")
        check_field(self.min_touch_weight <= 1, "min_touch_weight", "must be in (0, 1]")
