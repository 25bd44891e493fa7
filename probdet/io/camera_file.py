"""Camera model files (FORMATS.md ``probdet-camera/1``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.io.atomic import atomic_write_text
from probdet.io.yamlio import dump_yaml, load_yaml

__all__ = ["load_camera", "save_camera", "camera_from_spec"]


def load_camera(path: str | Path) -> HyperbolicMirror:
    """Read and validate a camera file; errors name the file and the field."""
    data = load_yaml(path)
    try:
        return HyperbolicMirror.from_mapping(data)
    except InputError as exc:
        raise exc.with_source(path) from None


def camera_from_spec(spec: Any, *, base: str | Path, source: str | Path) -> HyperbolicMirror:
    """Camera from a ``camera:`` entry: a path relative to ``base`` or an inline mapping."""
    if isinstance(spec, str):
        return load_camera(Path(base) / spec)
    if isinstance(spec, dict):
        try:
            return HyperbolicMirror.from_mapping(spec, require_format=False)
        except InputError as exc:
            where = f"camera: {exc.where}" if exc.where else "camera"
            raise InputError(exc.problem, source=source, where=where) from None
    raise InputError("must be a path to a camera file or an inline mapping", source=source,
                     where="field 'camera'")


def save_camera(camera: HyperbolicMirror, path: str | Path, *, comment: str | None = None) -> None:
    """Write ``camera`` as a camera file, atomically."""
    text = dump_yaml(camera.to_mapping())
    if comment:
        text = "".join(f"# {line}\n" for line in comment.splitlines()) + text
    atomic_write_text(path, text)
