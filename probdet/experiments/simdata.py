"""Changes an experiment makes to a simulated scenario's data: camera, pixel noise, odometry, light.

A :class:`SimChange` is what the ``sim:`` mapping of a scenario (and ``sim.*`` sweep axes)
describes; :func:`apply_sim_change` turns a scenario's :class:`~probdet.sim.simulation.Simulation` into
the changed one. The scenario's own random streams are kept, so a sweep over, say, pixel noise
renders the same people on the same routes with the same noise pattern scaled (common random
numbers: differences between sweep points come from the change, not from a new draw).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from probdet.errors import InputError

__all__ = [
    "IlluminationSpec",
    "SimChange",
    "parse_sim_change",
    "apply_sim_change",
    "changed_camera",
    "ODOMETRY_SIGMA_FIELDS",
]

# the random (per-step sigma) terms of probdet.odometry.OdometryNoise, which noise_scale multiplies;
# its bias terms (scale_error, heading_drift_rad_per_m) are left alone
ODOMETRY_SIGMA_FIELDS = ("trans_frac", "trans_floor_m", "rot_frac", "rot_per_m", "rot_floor_rad")


@dataclass(frozen=True, slots=True)
class IlluminationSpec:
    """A light change: every channel's gain goes to ``factor`` over ``duration_s`` from ``t_start_s``."""

    factor: float  # gain after the change [1]: 0.6 dims the light by 40 %, 1 leaves it unchanged
    t_start_s: float | None = None  # start of the change [s]; None: 40 % into the sequence
    duration_s: float = 0.5  # length of the (smoothstep) change [s]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.factor) and self.factor > 0):
            raise InputError(f"must be > 0, got {self.factor}", where="key 'factor'")
        if self.t_start_s is not None and not (math.isfinite(self.t_start_s) and self.t_start_s >= 0):
            raise InputError(f"must be >= 0 s, got {self.t_start_s}", where="key 't_start_s'")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise InputError(f"must be > 0 s, got {self.duration_s}", where="key 'duration_s'")


@dataclass(frozen=True, slots=True)
class SimChange:
    """Changes to a simulated sequence (all optional; the default changes nothing)."""

    pixel_noise_sigma: float | None = None  # camera noise, 1 sigma [grey levels] (scenarios use 2)
    odometry_noise_scale: float | None = None  # multiplies the odometry's random terms [1]
    odometry: tuple[tuple[str, float], ...] = ()  # OdometryNoise fields set to these values
    illumination: IlluminationSpec | None = None  # replaces the scenario's light change, if any
    camera: str | None = None  # a shipped camera model (models/cameras/NAME.yaml) replaces the default
    random: tuple[tuple[str, Any], ...] = ()  # factor ranges of the 'random' scenario ("group.key", value)
    contrast: float | None = None  # obstacle-base / skirting to floor colour distance [grey levels]
    # (scenarios with floor-like bases only: probdet.sim.scenarios.CONTRAST_SCENARIOS)

    def __post_init__(self) -> None:
        if self.pixel_noise_sigma is not None and not (
            math.isfinite(self.pixel_noise_sigma) and self.pixel_noise_sigma >= 0
        ):
            raise InputError(f"must be >= 0, got {self.pixel_noise_sigma}", where="key 'pixel_noise_sigma'")
        if self.odometry_noise_scale is not None and not (
            math.isfinite(self.odometry_noise_scale) and self.odometry_noise_scale >= 0
        ):
            raise InputError(f"must be >= 0, got {self.odometry_noise_scale}", where="key 'odometry_noise_scale'")
        if self.contrast is not None and not (math.isfinite(self.contrast) and 0 <= self.contrast <= 120):
            raise InputError(f"must be in [0, 120] grey levels, got {self.contrast}", where="key 'contrast'")

    def is_empty(self) -> bool:
        """True when nothing is changed."""
        return self == SimChange()

    def to_mapping(self) -> dict[str, Any]:
        """The ``sim:`` mapping that parses back to this change (only the keys that are set)."""
        out: dict[str, Any] = {}
        if self.pixel_noise_sigma is not None:
            out["pixel_noise_sigma"] = self.pixel_noise_sigma
        if self.odometry_noise_scale is not None:
            out["odometry_noise_scale"] = self.odometry_noise_scale
        if self.odometry:
            out["odometry"] = dict(self.odometry)
        if self.illumination is not None:
            out["illumination"] = {k: v for k, v in dataclasses.asdict(self.illumination).items() if v is not None}
        if self.camera is not None:
            out["camera"] = self.camera
        if self.random:
            from probdet.sim.random_ranges import ranges_to_mapping

            out["random"] = ranges_to_mapping(self.random)
        if self.contrast is not None:
            out["contrast"] = self.contrast
        return out


def _number(value: Any, where: str, *, optional: bool = False) -> float | None:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"must be a number, got {value!r}", where=f"key '{where}'")
    return float(value)


def parse_sim_change(mapping: Any, *, where: str = "sim") -> SimChange:
    """A :class:`SimChange` from a ``sim:`` mapping; errors name the key path under ``where``.

    Examples
    --------
    >>> parse_sim_change({"pixel_noise_sigma": 4, "illumination": {"factor": 0.6}}).illumination.factor
    0.6
    >>> parse_sim_change({"pixel_noise": 4})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    probdet.errors.InputError: key 'sim.pixel_noise': unknown key; valid keys are pixel_noise_sigma, ...
    """
    from probdet.odometry import OdometryNoise
    from probdet.params_from_mapping import build_params

    if not isinstance(mapping, Mapping):
        raise InputError(f"must be a mapping, got {mapping!r}", where=f"key '{where}'")
    valid = [f.name for f in dataclasses.fields(SimChange)]
    for key in mapping:
        if key not in valid:
            raise InputError(f"unknown key; valid keys are {', '.join(valid)}", where=f"key '{where}.{key}'")
    kwargs: dict[str, Any] = {}
    for key in ("pixel_noise_sigma", "odometry_noise_scale", "contrast"):
        if key in mapping:
            kwargs[key] = _number(mapping[key], f"{where}.{key}")
    if "odometry" in mapping:
        odo = mapping["odometry"]
        if not isinstance(odo, Mapping):
            raise InputError(
                f"must be a mapping of odometry noise fields, got {odo!r}", where=f"key '{where}.odometry'"
            )
        try:
            build_params(OdometryNoise, odo)  # names, types and values as the odometry model checks them
        except InputError as exc:
            raise InputError(
                exc.problem, where=f"key '{where}.odometry'" + (f", {exc.where}" if exc.where else "")
            ) from None
        kwargs["odometry"] = tuple(sorted((str(k), float(v)) for k, v in odo.items()))
    if "illumination" in mapping:
        ill = mapping["illumination"]
        ill_where = f"{where}.illumination"
        if not isinstance(ill, Mapping):
            raise InputError(f"must be a mapping, got {ill!r}", where=f"key '{ill_where}'")
        names = [f.name for f in dataclasses.fields(IlluminationSpec)]
        for key in ill:
            if key not in names:
                raise InputError(f"unknown key; valid keys are {', '.join(names)}", where=f"key '{ill_where}.{key}'")
        if "factor" not in ill:
            raise InputError("missing key 'factor' (the light's gain after the change)", where=f"key '{ill_where}'")
        spec = {k: _number(v, f"{ill_where}.{k}", optional=k == "t_start_s") for k, v in ill.items()}
        try:
            kwargs["illumination"] = IlluminationSpec(**spec)
        except InputError as exc:
            raise InputError(exc.problem, where=_nest(ill_where, exc.where)) from None
    if "camera" in mapping:
        kwargs["camera"] = _camera_name(mapping["camera"], f"{where}.camera")
    if "random" in mapping:
        from probdet.sim.random_ranges import parse_random_ranges

        kwargs["random"] = parse_random_ranges(mapping["random"], where=f"{where}.random")
    try:
        return SimChange(**kwargs)
    except InputError as exc:
        raise InputError(exc.problem, where=_nest(where, exc.where)) from None


def _camera_name(value: Any, where: str) -> str:
    """A shipped camera model's name, checked by loading the model (errors name the key)."""
    from probdet.io.models import camera_model_names, load_camera_model

    names = camera_model_names()
    if not isinstance(value, str) or value not in names:
        raise InputError(
            f"must name a camera model in models/cameras ({', '.join(names)}), got {value!r}", where=f"key '{where}'"
        )
    try:
        load_camera_model(value)
    except InputError as exc:
        raise InputError(str(exc), where=f"key '{where}'") from None
    return value


def _nest(prefix: str, where: str | None) -> str:
    """``key 'x'`` under ``prefix`` -> ``key 'prefix.x'``."""
    if where and where.startswith("key '"):
        return f"key '{prefix}.{where[5:-1]}'"
    return f"key '{prefix}'"


def changed_camera(sim: Any, name: str) -> Any:
    """The camera model ``name`` with the jitter the scenario gave its default camera (mirror centre
    up to 3 px off, focal length within 10 %): the same draws from the scenario's ``camera`` stream,
    so the seeds vary the camera as they did."""
    from probdet.io.models import load_camera_model
    from probdet.sim.simulation import streams
    from probdet.sim.world import random_camera

    return random_camera(streams(sim.name, sim.seed)["camera"], load_camera_model(name))


def apply_sim_change(sim: Any, change: SimChange, *, duration_s: float | None = None) -> Any:
    """The :class:`~probdet.sim.simulation.Simulation` ``sim`` with ``change`` applied and cut to ``duration_s``.

    Parameters
    ----------
    sim : probdet.sim.simulation.Simulation
    change : SimChange
    duration_s : float, optional
        Keep the first ``round(duration_s * fps)`` frames (at least one).
    """
    from probdet.sim.simulation import IlluminationChange

    if change.contrast is not None:  # the scene itself changes: rebuilt from the same seed and draws
        from probdet.sim.scenarios import CONTRAST_SCENARIOS

        if sim.name not in CONTRAST_SCENARIOS:
            raise InputError(
                f"scenario {sim.name!r} has no floor-like bases; contrast applies to "
                f"{', '.join(sorted(CONTRAST_SCENARIOS))}",
                where="key 'sim.contrast'",
            )
        sim = CONTRAST_SCENARIOS[sim.name](sim.seed, contrast=change.contrast)
    if change.camera is not None:
        sim = dataclasses.replace(sim, camera=changed_camera(sim, change.camera))
    if duration_s is not None:
        sim = dataclasses.replace(sim, n_frames=max(1, min(sim.n_frames, int(round(duration_s * sim.fps)))))
    sensor, odometry = sim.sensor, sim.odometry
    if change.pixel_noise_sigma is not None:
        sensor = dataclasses.replace(sensor, noise_sigma=change.pixel_noise_sigma)
    if change.illumination is not None:
        ill = change.illumination
        t0 = ill.t_start_s if ill.t_start_s is not None else 0.4 * sim.n_frames / sim.fps
        sensor = dataclasses.replace(
            sensor,
            change=IlluminationChange(
                t_start_s=t0, duration_s=ill.duration_s, factor_bgr=(ill.factor, ill.factor, ill.factor)
            ),
        )
    if change.odometry:
        odometry = dataclasses.replace(odometry, **dict(change.odometry))
    if change.odometry_noise_scale is not None:
        k = change.odometry_noise_scale
        odometry = dataclasses.replace(odometry, **{f: k * getattr(odometry, f) for f in ODOMETRY_SIGMA_FIELDS})
    return dataclasses.replace(sim, sensor=sensor, odometry=odometry)
