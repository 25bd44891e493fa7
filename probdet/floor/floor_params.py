"""Parameters of the floor stage: colour learning (eqs. 7, 8) and the boundary scan (Section 4.1)."""

from __future__ import annotations

from dataclasses import dataclass

from probdet.errors import InputError

__all__ = ["FloorParams"]


@dataclass(frozen=True, slots=True)
class FloorParams:
    """Floor learning and boundary scan (paper Sections 3.1.1 and 4.1)."""

    T_D: float = 18000.0  # eq. 7 merge-cost threshold [8-bit units x data] (paper: 18000)
    T_N: int = 10  # eq. 8 minimum representative-cluster size [data] (paper: 10)
    p: int = 3  # consecutive non-floor samples that make a boundary (paper: 3)
    n_rays: int = 360  # rays, one per degree (paper: 360)
    max_colour_data: int = 4000  # free-floor pixels used for learning (evenly subsampled)
    edge_margin_px: float = 3.0  # boundaries this close to the inner annulus edge are not obstacles
    # [px]: there the image blends into the robot's body, which does not move with the world
    rim_margin_px: float = -1.0  # the same at the outer edge (the mirror rim) [px]; -1: half the
    # tracking window, so that no tracked window reaches past the rim
    robust_h: float = 1.0  # share of the free-floor colours eq. 9's statistics come from (minimum covariance
    # determinant, floor/robust_stats.py) [1]; 1: the classical mean and covariance (the paper's)
    texture_support: float = 0.0  # Mahalanobis radius of the floor texture's support, put at the scan's start
    # threshold (floor/robust_stats.py) [1]; 0: eq. 9's covariance as learned (the paper's)
    follow_gain: bool = False  # test each frame's colours divided by the global gain since the floor was learnt
    # (a change of light or exposure scales every floor colour); False: as the paper, against the first frame's
    motion_test: float = 0.0  # confidence of the floor-motion test (floor/parallax.py): a sample whose grey level does
    # not follow the floor's motion under odometry since the previous frame is not floor, beside eq. 9 [1]; 0: off
    motion_align_px: float = 0.3  # that test's prediction error [px] ...
    motion_align_frac: float = 0.05  # ... and this share of the predicted image motion, in quadrature [1]
    motion_light_max: float = 1.25  # the most a change of light brightens the floor between two frames [1]; a sample
    # that keeps its colour's direction and is darker (a shadow) or at most this much brighter stays floor
    motion_ray_step: int = 1  # the test runs on every this-th ray, and on the rays within a step of one that
    # fails [rays]: an object as wide as a step holds a tested ray, its other rays are tested where it fails; 1: all
    motion_sample_step: int = 1  # the same along each ray [samples]: every this-th sample, then the samples within a
    # step of one that fails, so that every run of failing samples as long as a step is found whole; 1: all

    def __post_init__(self) -> None:
        if self.T_D <= 0 or self.T_N < 1 or self.p < 1 or not 8 <= self.n_rays <= 7200 or self.max_colour_data < 10:
            raise InputError(
                "floor parameters need T_D > 0, T_N >= 1, p >= 1, n_rays in 8 .. 7200 (0.05 deg apart), "
                f"max_colour_data >= 10; got {self.T_D}, {self.T_N}, {self.p}, {self.n_rays}, {self.max_colour_data}"
            )
        if not 0.5 < self.robust_h <= 1.0 or self.texture_support < 0:
            raise InputError(
                f"need 0.5 < robust_h={self.robust_h} <= 1 and texture_support={self.texture_support} >= 0"
            )
        if not (
            0.0 <= self.motion_test < 1.0
            and self.motion_align_px >= 0
            and 0.0 <= self.motion_align_frac <= 1.0
            and 1.0 <= self.motion_light_max <= 20.0
            and 1 <= self.motion_ray_step <= 16
            and 1 <= self.motion_sample_step <= 16
        ):
            raise InputError(
                f"need 0 <= motion_test={self.motion_test} < 1, motion_align_px={self.motion_align_px} >= 0, "
                f"0 <= motion_align_frac={self.motion_align_frac} <= 1, "
                f"1 <= motion_light_max={self.motion_light_max} <= 20, "
                f"1 <= motion_ray_step={self.motion_ray_step} <= 16, "
                f"1 <= motion_sample_step={self.motion_sample_step} <= 16"
            )
        if self.edge_margin_px < 0:
            raise InputError(f"edge_margin_px={self.edge_margin_px} must be >= 0")
