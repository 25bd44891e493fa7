"""Parameters of the probabilistic detector: one frozen dataclass per concern, each field one quantity.

Config files and ``make_detector("probabilistic", camera, config)`` name the parameters flat, by
field name (``confidence: 0.99``, ``max_age_s: 5``); ``floor``, ``lk`` and ``odometry`` take nested
mappings. :meth:`ProbParams.from_mapping` puts each flat key into its group and refuses an unknown
one with the valid ones listed; :meth:`ProbParams.to_mapping` gives the same flat mapping back.
Defaults come from the physics of the camera and the tracker, not from a data set.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from probdet.errors import InputError
from probdet.floor import FloorLight, FloorParams
from probdet.odometry import OdometryNoise
from probdet.params_from_mapping import build_params
from probdet.tracking import LKParams

__all__ = [
    "MeasurementNoise",
    "ProcessNoise",
    "Evidence",
    "TrackRules",
    "Threshold",
    "Grouping",
    "EgoScale",
    "ProbParams",
    "FLAT_KEYS",
    "V_STATIC_VAR",
]

V_STATIC_VAR = 1e-6  # the static model's velocity noise [m^2/s^2 per step]: its v stays 0


def _positive(obj: Any, *names: str) -> None:
    for name in names:
        if not getattr(obj, name) > 0:
            raise InputError(f"{name}={getattr(obj, name)} must be > 0")


def _non_negative(obj: Any, *names: str) -> None:
    for name in names:
        if not getattr(obj, name) >= 0:
            raise InputError(f"{name}={getattr(obj, name)} must be >= 0")


@dataclass(frozen=True, slots=True)
class MeasurementNoise:
    """Noise of a tracked pixel and how it maps to the floor (``R = J^-1 S_px J^-T``, noise.py)."""

    pixel_sigma: float = 0.0  # 1-sigma tracked-pixel noise [px]; 0: estimated online, from the camera file's value
    pixel_sigma_min: float = 0.03  # lower bound of the online estimate [px]
    pixel_sigma_rate: float = 0.1  # weight of each frame in the online estimate [1]
    radial_sigma_px: float = 1.0  # extra 1-sigma along the ray of a new point, where the scan found it [px]
    aperture_power: float = 2.0  # along-edge error growth with the window's eigenvalue ratio [1]; 0: isotropic
    depth_mixture: float = 0.0  # factor on the noise of a window straddling a nearer surface (mixture.py); 0: off
    depth_mixture_measured: bool = True  # the nearer surface moves as its own track measured, not as a static one
    jacobian_noise: bool = True  # ablation: False gives every point the isotropic iso_sigma_m
    iso_sigma_m: float = 0.05  # 1-sigma isotropic, range-independent floor noise of that ablation [m]

    def __post_init__(self) -> None:
        _positive(self, "radial_sigma_px", "iso_sigma_m")
        _non_negative(self, "pixel_sigma", "depth_mixture")


@dataclass(frozen=True, slots=True)
class ProcessNoise:
    """Process noise of the two models over one step (noise.py)."""

    edge_slide: float = 1.0  # slide along an edge per frame, as a fraction of the predicted image motion [1]
    static_jitter_px: float = 0.1  # random walk of a static point's image position [px / sqrt(s)]
    motion_jitter: float = 0.05  # 1-sigma error of a static point's predicted image motion, fraction of it [1]
    accel_sigma: float = 1.0  # white-noise acceleration of a moving person [m / s^1.5]
    odometry_noise: bool = True  # ablation: False ignores odometry errors

    def __post_init__(self) -> None:
        if not self.motion_jitter >= 0:
            raise InputError(f"motion_jitter={self.motion_jitter} must be >= 0")
        _positive(self, "static_jitter_px", "accel_sigma")


@dataclass(frozen=True, slots=True)
class Evidence:
    """The two-model IMM's evidence and the decision that a point moves."""

    confidence: float = 0.95  # chi-square gate of the CE and posterior needed to call a point moving [1]
    temporal: bool = True  # ablation: False restarts every track each frame (no evidence over time)
    birth_speed_sigma: float = 1.5  # prior 1-sigma speed of a new track's moving model [m/s]
    start_rate: float = 0.0  # static -> moving switching rate: floor and furniture do not start to move [1/s]
    stop_rate: float = 0.2  # moving -> static switching rate: a person moves for ~1/stop_rate s at a time [1/s]
    min_model_probability: float = 1e-3  # floor of each model's probability: evidence can always turn [1]
    prior_moving: float = 0.05  # probability that a newly seen point moves [1]
    edge_prior: float = 0.0  # probability that a newly seen point is a static edge above the floor (height.py); 0: off
    edge_max_height: float = 0.9  # edges' heights are uniform below this fraction of the mirror focus' height [1]
    drift_test: bool = False  # also call a point moving when its summed static innovations drift (drift.py)
    drift_confidence: float = 0.999  # chi-square level of that test [1]
    drift_radial: bool = True  # test the sums along the line of sight only (1 dof); False: both directions
    drift_tau_s: float = 1.0  # time constant of the sums' forgetting: how long a mover keeps its velocity [s]
    drift_min_s: float = 0.2  # history a track needs before the test may call it [s]

    def __post_init__(self) -> None:
        if not 0.5 <= self.confidence < 1.0:
            raise InputError(f"confidence={self.confidence} must be in [0.5, 1)")
        _positive(self, "birth_speed_sigma")
        _non_negative(self, "start_rate", "stop_rate")
        if not 0 <= self.min_model_probability < 0.5:
            raise InputError(f"min_model_probability={self.min_model_probability} must be in [0, 0.5)")
        if not 0 < self.prior_moving < 1:
            raise InputError(f"prior_moving={self.prior_moving} must be in (0, 1)")
        if not 0 <= self.edge_prior < 1:
            raise InputError(f"edge_prior={self.edge_prior} must be in [0, 1)")
        if not 0 < self.edge_max_height < 1:
            raise InputError(f"edge_max_height={self.edge_max_height} must be in (0, 1)")
        if not 0.5 <= self.drift_confidence < 1.0:
            raise InputError(f"drift_confidence={self.drift_confidence} must be in [0.5, 1)")
        _positive(self, "drift_tau_s")
        _non_negative(self, "drift_min_s")


@dataclass(frozen=True, slots=True)
class TrackRules:
    """Births, deaths and the tracking windows of the point tracks (tracks.py)."""

    match_px: float = 3.0  # a track this close to its ray's boundary, along the ray, follows it [px]
    occlusion_jump_px: float = 6.0  # no track where the boundary is this much farther than a neighbour's [px]; 0: off
    occlusion_gate: bool = False  # that test by the chi-square gate on the floor ranges (junction.py), not jump_px
    occlusion_confidence: float = 0.95  # confidence of that gate (1 dof) [1]
    occlusion_static_only: bool = False  # only static contacts (not the moving points' rays) make junctions
    mover_occlusion: bool = False  # no track where the contact lies beside a nearer MOVING contact (by that gate)
    jump_gate: bool = False  # a track ends where the contact on its ray jumps in depth by that gate (junction.py)
    max_age_s: float = 10.0  # tracks are re-seeded at least this often [s]
    scan_grace_s: float = 0.0  # a followed track survives this long while its ray's scan finds no boundary [s]
    rim_window_px: int = 7  # odd Lucas-Kanade window of points whose main window would cross the rim [px]; 0: none
    recentre: bool = True  # centre the next tracking window on the filtered point, not the raw tracker output
    # take the affine term of the static motion field out of the tracker output (motion_field.py): of the
    # step's rotation, exact at every height ("turn", default, with the floor-motion test: docs/probabilistic.md
    # "As defaults?"), of the whole step on a floor ("floor"), or not ("off")
    centre_motion: Literal["off", "turn", "floor"] = "turn"
    # "turn" only where the step's rotation differs from none at this confidence (1 dof) under the odometry's
    # own noise (a straight drive's heading noise is no turn of the image); 0: wherever the term can exceed 0.01 px
    centre_motion_confidence: float = 0.95
    gain_compensation: bool = True  # track on the previous image times the global gain between frames
    history: int = 4  # frames the front end keeps (only the previous one is used)

    def __post_init__(self) -> None:
        _positive(self, "match_px", "max_age_s")
        _non_negative(self, "scan_grace_s")
        if self.centre_motion not in ("turn", "floor", "off"):
            raise InputError(f"centre_motion={self.centre_motion!r} must be 'turn', 'floor' or 'off'")
        if not 0.5 <= self.occlusion_confidence < 1.0:
            raise InputError(f"occlusion_confidence={self.occlusion_confidence} must be in [0.5, 1)")
        if not (self.centre_motion_confidence == 0.0 or 0.5 <= self.centre_motion_confidence < 1.0):
            raise InputError(f"centre_motion_confidence={self.centre_motion_confidence} must be 0 or in [0.5, 1)")
        if (self.occlusion_gate or self.occlusion_static_only) and not self.occlusion_jump_px > 0:
            raise InputError(
                "occlusion_gate and occlusion_static_only refine the junction test, which occlusion_jump_px=0 turns off"
            )


@dataclass(frozen=True, slots=True)
class Threshold:
    """The paper's dynamic threshold of eq. 9 per ray, and which gate failures re-detect (redetect.py)."""

    redetect: str = "new"  # re-detected with sigma - dsigma: "new" (seeded last frame), "all" or "off"
    sigma_start: float = 8.0  # eq. 9 threshold of each ray at the start and its ceiling [1]
    sigma_min: float = 3.0  # lowest threshold a re-detection may use [1]
    dsigma: float = 0.5  # step of the threshold on a re-detection [1]
    sigma_recover: float = 0.01  # rise of a ray's threshold per frame its point passes the gate [1]

    def __post_init__(self) -> None:
        _positive(self, "dsigma")
        _non_negative(self, "sigma_recover")
        if not 0 < self.sigma_min <= self.sigma_start:
            raise InputError("need 0 < sigma_min <= sigma_start")
        if self.redetect not in ("new", "all", "off"):
            raise InputError(f"redetect={self.redetect!r} must be 'new', 'all' or 'off'")


@dataclass(frozen=True, slots=True)
class Grouping:
    """Grouping of moving points into detections (paper Section 4.1)."""

    group_deg: float = 10.0  # moving points this close in bearing group [deg]
    group_m: float = 0.8  # moving points this close on the floor also group: one person's legs [m]
    min_points: int = 1  # points a group needs to be a detection
    link_max_m: float = 0.0  # neighbours farther apart on the floor never group: a person's footprint [m]; 0: off
    extent_max_m: float = 0.0  # a group wider than this on the floor is cut at its longest link [m]; 0: off
    contact_m: float = 0.0  # a group's bearing from its points this close behind its nearest one [m]; 0: all
    flank_reach_m: float = 0.0  # a group this near across the line of sight to a nearer one is its flank [m]; 0: off
    flank_m: float = 0.5  # how much nearer that group's contact must be [m]

    def __post_init__(self) -> None:
        _non_negative(self, "group_m", "link_max_m", "extent_max_m", "contact_m", "flank_reach_m", "flank_m")

    def keywords(self) -> dict[str, float | int]:
        """The keywords of :func:`probdet.detectors.grouping.group_points` these parameters give (bearing gap in rad).

        Examples
        --------
        >>> Grouping().keywords()["max_gap_m"]
        0.8
        """
        return {
            "max_gap_rad": math.radians(self.group_deg),
            "min_points": self.min_points,
            "max_gap_m": self.group_m,
            "max_link_m": self.link_max_m,
            "max_extent_m": self.extent_max_m,
            "contact_m": self.contact_m,
            "flank_reach_m": self.flank_reach_m,
            "flank_m": self.flank_m,
        }


@dataclass(frozen=True, slots=True)
class EgoScale:
    """Online factors of the odometry (translation, rotation, yaw per metre) from the static points (ego_scale.py)."""

    ego_scale: bool = False  # estimate the factors online (docs/probabilistic.md); False: the odometry as it reports
    trans_scale_sigma: float = 0.0  # prior 1-sigma of the translation factor about 1 [1]; 0: not estimated
    rot_scale_sigma: float = 0.05  # prior 1-sigma of the rotation factor about 1 [1]; 0: not estimated
    yaw_bias_sigma: float = 0.0  # prior 1-sigma of the yaw per metre driven [rad/m]; 0: not estimated
    scale_walk: float = 0.005  # random walk of the two scale factors [1/sqrt(s)]
    yaw_bias_walk: float = 0.005  # random walk of the yaw per metre [rad/m/sqrt(s)]
    scale_max_moving: float = 0.02  # largest probability of moving of a point that calibrates [1]
    scale_min_points: int = 20  # fewest such points a frame needs to update the factors
    scale_huber: float = 2.0  # Huber bound of a point's Mahalanobis residual, first passes [sigma]
    scale_tukey: float = 4.685  # Tukey biweight bound of a point's Mahalanobis residual, last passes [sigma]
    scale_frame_huber: float = 3.4  # Huber bound of a frame's innovation of the factors [sigma]
    scale_edge_px: float = 10.0  # along-edge 1-sigma of a window on an edge, per unit of e/(1-e) [px]; 0: none
    scale_min_speed: float = 0.1  # slowest step whose translation scale is observed [m/s]
    scale_min_turn_rate: float = 0.1  # slowest turn whose rotation scale is observed [rad/s]
    # what measures the translation factor: the static points ("points"; their edges above the floor read it
    # long), or the floor's own texture before the boundary ("floor": parallax.floor_translation_error over
    # a baseline of at least trans_floor_baseline_m, from the front end's kept frames)
    trans_scale_source: Literal["points", "floor"] = "points"
    trans_floor_baseline_m: float = 0.03  # shortest baseline of the floor's reading (shorter ones read short) [m]

    def __post_init__(self) -> None:
        if self.trans_scale_source not in ("points", "floor"):
            raise InputError(f"trans_scale_source={self.trans_scale_source!r} must be 'points' or 'floor'")
        _positive(self, "scale_huber", "scale_tukey", "scale_frame_huber")
        _non_negative(self, "trans_floor_baseline_m")
        _non_negative(self, "trans_scale_sigma", "rot_scale_sigma", "yaw_bias_sigma", "scale_walk", "yaw_bias_walk")
        _non_negative(self, "scale_edge_px", "scale_min_speed", "scale_min_turn_rate")
        if not 0 < self.scale_max_moving < 1:
            raise InputError(f"scale_max_moving={self.scale_max_moving} must be in (0, 1)")
        if not self.scale_min_points >= 3:
            raise InputError(f"scale_min_points={self.scale_min_points} must be >= 3")


_GROUPS: dict[str, type] = {
    "measurement": MeasurementNoise,
    "process": ProcessNoise,
    "evidence": Evidence,
    "tracks": TrackRules,
    "threshold": Threshold,
    "grouping": Grouping,
    "ego": EgoScale,
    "light": FloorLight,
}
_NESTED: dict[str, type] = {"floor": FloorParams, "lk": LKParams, "odometry": OdometryNoise}
_GROUP_OF = {f.name: group for group, cls in _GROUPS.items() for f in dataclasses.fields(cls)}
FLAT_KEYS: tuple[str, ...] = tuple(_NESTED) + tuple(_GROUP_OF)  # the keys a config may set


@dataclass(frozen=True, slots=True)
class ProbParams:
    """Parameters of the probabilistic detector, by concern; build them from flat keys with :meth:`from_mapping`."""

    # floor learning and the ray scan (front end): robust floor statistics, the frame's gain divided out, and the
    # floor-motion test on every 6th sample of a ray (docs/probabilistic.md "As defaults?")
    floor: FloorParams = field(
        default_factory=lambda: FloorParams(robust_h=0.75, follow_gain=True, motion_test=0.999, motion_sample_step=6)
    )
    # Lucas-Kanade; the forward-backward check is local, back from the original point with one level
    lk: LKParams = field(default_factory=lambda: LKParams(fb_levels=1))
    odometry: OdometryNoise = field(default_factory=OdometryNoise)  # the wheel odometry's assumed noise
    measurement: MeasurementNoise = field(default_factory=MeasurementNoise)
    process: ProcessNoise = field(default_factory=ProcessNoise)
    evidence: Evidence = field(default_factory=Evidence)
    tracks: TrackRules = field(default_factory=TrackRules)
    threshold: Threshold = field(default_factory=Threshold)
    grouping: Grouping = field(default_factory=Grouping)
    ego: EgoScale = field(default_factory=EgoScale)
    # the floor test under shade and highlights (floor/lighting.py), on
    light: FloorLight = field(default_factory=lambda: FloorLight(lit_floor=True))

    def __post_init__(self) -> None:
        rim = self.tracks.rim_window_px
        if rim != 0 and not (3 <= rim < self.lk.window_px and rim % 2 == 1):
            raise InputError(
                f"rim_window_px={rim} must be 0 or an odd integer in [3, lk.window_px={self.lk.window_px})"
            )

    @property
    def rim_noise_scale(self) -> float:
        """Factor [1] on the tracking noise of a point followed with the rim window: the main window's
        side over the rim window's (Lucas-Kanade's error falls as the square root of the pixel count)."""
        return self.lk.window_px / max(self.tracks.rim_window_px, 1)

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any] | None) -> ProbParams:
        """The parameters with ``config``'s flat overrides (keys: :data:`FLAT_KEYS`), checked.

        Examples
        --------
        >>> ProbParams.from_mapping({"confidence": 0.99, "lk": {"levels": 2}}).evidence.confidence
        0.99
        >>> ProbParams.from_mapping({"confidense": 0.99})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        probdet.errors.InputError: unknown parameter 'confidense'; valid: accel_sigma, ... yaw_bias_walk
        """
        defaults = cls()
        by_group: dict[str, dict[str, Any]] = {name: {} for name in _GROUPS}
        nested: dict[str, Any] = {}
        for key, value in dict(config or {}).items():
            if key in _NESTED:
                if not isinstance(value, Mapping):
                    raise InputError(f"parameter '{key}' must be a mapping")
                # a nested mapping updates this class's default (lk's is not LKParams()'s), not its class's
                nested[key] = build_params(_NESTED[key], value, where=key, base=getattr(defaults, key))
            elif key in _GROUP_OF:
                by_group[_GROUP_OF[key]][key] = value
            else:
                raise InputError(f"unknown parameter '{key}'; valid: {', '.join(sorted(FLAT_KEYS))}")
        # a flat key updates this class's default of its group (light's is not FloorLight()'s), as a nested mapping does
        groups = {name: build_params(_GROUPS[name], by_group[name], base=getattr(defaults, name)) for name in _GROUPS}
        return cls(**nested, **groups)

    def to_mapping(self) -> dict[str, Any]:
        """The flat mapping of every parameter (what :meth:`from_mapping` takes back; for resolved configs)."""
        out: dict[str, Any] = {name: dataclasses.asdict(getattr(self, name)) for name in _NESTED}
        for name in _GROUPS:
            out.update(dataclasses.asdict(getattr(self, name)))
        return out
