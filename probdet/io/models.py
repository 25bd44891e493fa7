"""Parameter files under ``models/``: odometry error models (``probdet-odometry/1``) and cameras.

A model is named by a path to a YAML file, or by a bare name (``default``, ``scale3pct``) looked up
in the repository's ``models/odometry/`` (or ``models/cameras/``) directory.
"""

from __future__ import annotations

from pathlib import Path

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.io.camera_file import load_camera
from probdet.io.yamlio import load_yaml
from probdet.odometry import OdometryLimits, OdometryNoise

__all__ = [
    "models_dir",
    "load_odometry_model",
    "load_odometry_limits",
    "odometry_model_names",
    "load_camera_model",
    "camera_model_names",
]


def models_dir() -> Path:
    """The repository's ``models/`` directory (next to the ``probdet`` package)."""
    return Path(__file__).resolve().parents[2] / "models"


def _resolve(name_or_path: str | Path, kind: str) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.parent != Path("."):
        return p
    return models_dir() / kind / f"{p.name}.yaml"


def _names(kind: str) -> list[str]:
    """Names of the models shipped in ``models/<kind>/``."""
    d = models_dir() / kind
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def _existing(name_or_path: str | Path, kind: str, what: str) -> Path:
    """The file of a model named by path or shipped name; a missing one is refused with the names."""
    path = _resolve(name_or_path, kind)
    if not path.exists():
        raise InputError(f"{what} not found (shipped models: {', '.join(_names(kind)) or 'none found'})", source=path)
    return path


def camera_model_names() -> list[str]:
    """Names of the camera models shipped in ``models/cameras/``."""
    return _names("cameras")


def load_camera_model(name_or_path: str | Path) -> HyperbolicMirror:
    """A camera file (``probdet-camera/1``) by path or by the name of a shipped model.

    Examples
    --------
    >>> load_camera_model("vga").width
    640
    """
    return load_camera(_existing(name_or_path, "cameras", "camera model"))


def odometry_model_names() -> list[str]:
    """Names of the odometry models shipped in ``models/odometry/``."""
    return _names("odometry")


def load_odometry_model(name_or_path: str | Path) -> OdometryNoise:
    """Read an odometry error model; errors name the file and the field.

    Examples
    --------
    >>> load_odometry_model("scale3pct").scale_error
    0.03
    """
    path = _existing(name_or_path, "odometry", "odometry model")
    data = load_yaml(path)
    try:
        return OdometryNoise.from_mapping(data)
    except InputError as exc:
        raise exc.with_source(path) from None
    except TypeError as exc:
        raise InputError(f"bad odometry model: {exc}", source=path) from None


def load_odometry_limits(name_or_path: str | Path = "default") -> OdometryLimits:
    """The physical limits (``limits:``) of an odometry model; a model without them gets the defaults.

    Readers of recorded odometry (sequences, bags, videos) check it against the shipped
    ``default`` model's limits (:func:`probdet.odometry.implausible_motion`).

    Examples
    --------
    >>> load_odometry_limits().speed_m_s
    3.0
    """
    path = _existing(name_or_path, "odometry", "odometry model")
    data = load_yaml(path)
    try:
        return OdometryLimits.from_mapping(data.get("limits"))
    except InputError as exc:
        raise exc.with_source(path) from None
    except TypeError as exc:
        raise InputError(f"bad odometry limits: {exc}", source=path) from None
