"""Camera model files (FORMATS.md ``probdet-camera/1``) and their unified-model twin.

``probdet-unified/1`` holds the same camera as the unified (Mei / Geyer-Daniilidis) central
catadioptric model of OpenCV's omnidir module, GTSAM's ``Cal3Unified`` and Kalibr's ``omni``
camera: ``xi``, ``fx = fy = gamma``, ``cx``, ``cy`` (no skew, no distortion), plus what probdet
needs to come back to the hyperbolic mirror: the data-sheet ``c``, the floor height ``Z`` and
the usable annulus. docs/camera.md derives the equivalence and maps the fields onto each tool.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from probdet.camera import HyperbolicMirror, UnifiedCamera
from probdet.errors import InputError, check_format
from probdet.io.atomic import atomic_write_text
from probdet.io.yamlio import dump_yaml, load_yaml

__all__ = [
    "load_camera",
    "save_camera",
    "camera_from_spec",
    "load_unified",
    "save_unified",
    "UNIFIED_FORMAT",
    "check_annulus_in_image",
    "wide_mirror_note",
]

UNIFIED_FORMAT = "probdet-unified/1"
_UNIFIED_REQUIRED = ("xi", "fx", "fy", "cx", "cy", "c", "Z", "r_min_px", "r_max_px")
_UNIFIED_OPTIONAL = ("format", "model", "skew", "distortion", "width", "height", "mount", "pixel_sigma")
_FOCAL_RTOL = 1e-6  # fx and fy must agree this well: the mirror model has one focal length


def load_camera(path: str | Path, *, allow_unified: bool = False) -> HyperbolicMirror:
    """Read and validate a camera file; errors name the file and the field.

    ``allow_unified=True`` also accepts a ``probdet-unified/1`` file (see :func:`load_unified`).
    """
    data = load_yaml(path)
    try:
        fmt = data.get("format")
        if allow_unified and isinstance(fmt, str) and fmt.partition("/")[0] == "probdet-unified":
            return _physical(_unified_from_mapping(data))
        return _physical(HyperbolicMirror.from_mapping(data))
    except InputError as exc:
        raise exc.with_source(path) from None
    except ArithmeticError as exc:  # a number so large or small that the mirror maths breaks down
        raise _out_of_range(exc, data, path) from None


def camera_from_spec(spec: Any, *, base: str | Path, source: str | Path) -> HyperbolicMirror:
    """Camera from a ``camera:`` entry: a path relative to ``base`` or an inline mapping."""
    if isinstance(spec, str):
        return load_camera(Path(base) / spec)
    if isinstance(spec, dict):
        try:
            return _physical(HyperbolicMirror.from_mapping(spec, require_format=False))
        except InputError as exc:
            where = f"camera: {exc.where}" if exc.where else "camera"
            raise InputError(exc.problem, source=source, where=where) from None
        except ArithmeticError as exc:
            raise _out_of_range(exc, spec, source, prefix="camera: ") from None
    raise InputError("must be a path to a camera file or an inline mapping", source=source, where="field 'camera'")


def wide_mirror_note(camera: HyperbolicMirror) -> str | None:
    """A one-line note when ``camera``'s horizon lies inside its rim (a wide mirror, or a calibration to check):
    the floor is then taken to ``floor_r_max_px`` only. None otherwise."""
    if camera.floor_r_max_px >= camera.r_max_px:
        return None
    return (
        f"note: the horizon ({camera.horizon_px:.1f} px) lies inside r_max_px {camera.r_max_px:g}: the floor is "
        f"taken to {camera.floor_r_max_px:.1f} px (a wide mirror; if it is not one, check the fit)"
    )


def check_annulus_in_image(
    camera: HyperbolicMirror,
    width: int,
    height: int,
    *,
    source: str | Path | None = None,
    where: str | None = None,
    image: str | None = None,
) -> None:
    """Refuse a usable annulus (radius ``r_max_px`` around ``(cx, cy)``) that leaves a ``width`` x ``height`` image.

    Parameters
    ----------
    camera : HyperbolicMirror
    width, height : int
        Image size [px] (of the frames, or of the camera file).
    source, where : optional
        Named in the error (the file and the field that gives the camera).
    image : str, optional
        The frame the size comes from, named in the error.
    """
    # pixel centres run from 0 to width - 1 (height - 1): the circle must stay between them
    inner = min(camera.cx, camera.cy, width - 1 - camera.cx, height - 1 - camera.cy)
    if camera.r_max_px > inner:
        of = f" ({image})" if image else ""
        raise InputError(
            f"the usable annulus leaves the {width}x{height} image{of}: r_max_px {camera.r_max_px:g} "
            f"but the mirror axis ({camera.cx:g}, {camera.cy:g}) is {inner:g} px from the nearest "
            "edge",
            source=source,
            where=where,
        )


def _physical(camera: HyperbolicMirror) -> HyperbolicMirror:
    """``camera`` after the checks that need more than its own fields' ranges: the image size, if known.

    A rim at or beyond the horizon radius is a wide mirror's: the annulus beyond the horizon images walls and
    ceiling, and the floor is taken inside it only (:attr:`HyperbolicMirror.floor_r_max_px`).
    """
    if camera.width is not None and camera.height is not None:
        try:
            check_annulus_in_image(camera, camera.width, camera.height)
        except InputError as exc:
            raise InputError(exc.problem, where="field 'r_max_px'") from None
    return camera


def save_camera(camera: HyperbolicMirror, path: str | Path, *, comment: str | None = None) -> None:
    """Write ``camera`` as a camera file, atomically."""
    text = dump_yaml(camera.to_mapping())
    if comment:
        text = "".join(f"# {line}\n" for line in comment.splitlines()) + text
    atomic_write_text(path, text)


# ------------------------------------------------------------------ unified model
def save_unified(camera: HyperbolicMirror, path: str | Path, *, comment: str | None = None) -> None:
    """Write ``camera`` as a ``probdet-unified/1`` file, atomically.

    The file's ``xi``, ``fx``, ``fy``, ``cx``, ``cy`` are OpenCV omnidir's ``xi`` and ``K``
    (with ``D = 0``), GTSAM ``Cal3Unified(fx, fy, 0, cx, cy, 0, 0, 0, 0, xi)`` and Kalibr's
    ``intrinsics: [xi, fx, fy, cx, cy]``; ``c``, ``Z``, the annulus and the mount bring it back.
    """
    uc = camera.unified()
    data: dict[str, Any] = {
        "format": UNIFIED_FORMAT,
        "model": "unified",
        "xi": float(uc.xi),
        "fx": float(uc.gamma),
        "fy": float(uc.gamma),
        "skew": 0.0,
        "cx": float(uc.cx),
        "cy": float(uc.cy),
        "distortion": [0.0, 0.0, 0.0, 0.0],
    }
    if camera.width is not None:
        data["width"] = camera.width
    if camera.height is not None:
        data["height"] = camera.height
    data.update(
        {
            "c": float(camera.c),
            "Z": float(camera.Z),
            "r_min_px": float(camera.r_min_px),
            "r_max_px": float(camera.r_max_px),
            "mount": {"x": float(camera.mount_x), "y": float(camera.mount_y)},
            "pixel_sigma": float(camera.pixel_sigma),
        }
    )
    head = (
        "Unified (Mei / Geyer-Daniilidis) model of a probdet hyperbolic-mirror camera.\n"
        "xi, fx = fy = gamma, cx, cy: OpenCV omnidir (D = 0), GTSAM Cal3Unified, Kalibr omni.\n"
        "Unified frame: origin at the mirror focus, (x, y, z) = (X, Y, c - Z) of mirror\n"
        "coordinates, z toward the floor; left-handed (docs/camera.md).\n"
        "c, Z, r_min_px, r_max_px, mount, pixel_sigma: what probdet needs to come back."
    )
    if comment:
        head = comment + "\n" + head
    text = "".join(f"# {line}\n" for line in head.splitlines()) + dump_yaml(data)
    atomic_write_text(path, text)


def load_unified(path: str | Path) -> HyperbolicMirror:
    """Read a ``probdet-unified/1`` file as the hyperbolic-mirror camera it describes.

    ``beta = (1 - sqrt(1 - xi^2)) / xi``, ``b = beta c``, ``f = gamma (1 + beta^2) / (1 - beta^2)``.
    Refused, naming the file and field: unknown fields or format major, ``fx != fy`` (relative
    difference above 1e-6: the mirror model has one focal length; set both to their mean to
    accept the approximation), a non-zero skew or distortion, ``xi`` outside (0, 1), and every
    check of :class:`~probdet.camera.HyperbolicMirror`.
    """
    data = load_yaml(path)
    try:
        return _physical(_unified_from_mapping(data))
    except InputError as exc:
        raise exc.with_source(path) from None
    except ArithmeticError as exc:
        raise _out_of_range(exc, data, path) from None


def _out_of_range(exc: ArithmeticError, data: dict[str, Any], source: str | Path, *, prefix: str = "") -> InputError:
    """The error for a camera whose numbers overflow or divide by zero, naming the odd field."""
    odd = [
        k
        for k, v in data.items()
        if isinstance(v, int | float) and not isinstance(v, bool) and v != 0 and not 1e-100 < abs(v) < 1e100
    ]
    where = f"{prefix}field '{odd[0]}'" if odd else (prefix.rstrip(": ") or None)
    return InputError(f"value out of range for a camera ({type(exc).__name__}: {exc})", source=source, where=where)


def _num(data: dict[str, Any], key: str) -> float:
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or abs(v) > 1e300 or not math.isfinite(float(v)):
        raise InputError(f"must be a finite number, got {v!r}", where=f"field '{key}'")
    return float(v)


def _unified_from_mapping(data: dict[str, Any]) -> HyperbolicMirror:
    if "format" not in data:
        raise InputError(f"missing 'format: {UNIFIED_FORMAT}'", where="field 'format'")
    check_format(data["format"], UNIFIED_FORMAT)
    if data.get("model", "unified") != "unified":
        raise InputError(
            f"unknown model {data['model']!r}; a {UNIFIED_FORMAT} file holds 'unified'", where="field 'model'"
        )
    known = set(_UNIFIED_REQUIRED) | set(_UNIFIED_OPTIONAL)
    for k in data:
        if k not in known:
            raise InputError(f"unknown field; known fields are {sorted(known)}", where=f"field '{k}'")
    for k in _UNIFIED_REQUIRED:
        if k not in data:
            raise InputError("missing required field", where=f"field '{k}'")
    v = {k: _num(data, k) for k in _UNIFIED_REQUIRED}
    if v["fx"] <= 0.0:
        raise InputError(f"must be > 0 px, got {v['fx']}", where="field 'fx'")
    if abs(v["fx"] - v["fy"]) > _FOCAL_RTOL * abs(v["fx"]):
        raise InputError(
            f"fy = {v['fy']} differs from fx = {v['fx']}: the hyperbolic-mirror model "
            "has one focal length (set both to their mean to accept that)",
            where="field 'fy'",
        )
    if "skew" in data and _num(data, "skew") != 0.0:
        raise InputError("must be 0: the hyperbolic-mirror model has no skew", where="field 'skew'")
    dist = data.get("distortion", [0.0, 0.0, 0.0, 0.0])
    if (
        not isinstance(dist, list)
        or len(dist) != 4
        or any(isinstance(d, bool) or not isinstance(d, int | float) or d != 0 for d in dist)
    ):
        raise InputError(
            f"must be [0, 0, 0, 0] (k1, k2, p1, p2): the hyperbolic-mirror model has no lens distortion, got {dist!r}",
            where="field 'distortion'",
        )
    kwargs: dict[str, Any] = {}
    if "pixel_sigma" in data:
        kwargs["pixel_sigma"] = _num(data, "pixel_sigma")
    mount = data.get("mount") or {}
    if not isinstance(mount, dict) or set(mount) - {"x", "y"}:
        raise InputError("must be a mapping {x: metres, y: metres}", where="field 'mount'")
    for axis in ("x", "y"):
        if axis in mount:
            kwargs[f"mount_{axis}"] = _num(mount, axis)
    for k in ("width", "height"):
        if k in data:
            w = data[k]
            if isinstance(w, bool) or not isinstance(w, int):
                raise InputError(f"must be a positive integer, got {w!r}", where=f"field '{k}'")
            kwargs[k] = w
    uc = UnifiedCamera(xi=v["xi"], gamma=v["fx"], cx=v["cx"], cy=v["cy"])
    return HyperbolicMirror.from_unified(
        uc, c=v["c"], Z=v["Z"], r_min_px=v["r_min_px"], r_max_px=v["r_max_px"], **kwargs
    )
