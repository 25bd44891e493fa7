"""Frozen parameter dataclasses from plain mappings (config files, ``--config`` overrides)."""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from probdet.errors import InputError

__all__ = ["build_params", "params_to_mapping"]

T = TypeVar("T")
# no setting of a config is this large (metres, pixels, seconds, frames, counts); beyond, numbers overflow
MAX_FLOAT = 1e9
MAX_INT = 10**6


def build_params(cls: type[T], mapping: Mapping[str, Any] | None, *, where: str = "", base: T | None = None) -> T:
    """Instantiate dataclass ``cls`` from ``mapping``; nested dataclass fields take nested mappings.

    Unknown keys are refused with the valid ones listed, and types are checked (an int is
    accepted for a float field); the dataclass's own ``__post_init__`` checks values. The keys left out
    keep ``base``'s values (the class's defaults when None); a nested mapping updates the nested field's
    default (its ``default_factory``'s instance, which may differ from its class's defaults), not the
    nested class's own defaults.

    Examples
    --------
    >>> from probdet.tracking import LKParams
    >>> build_params(LKParams, {"levels": 2}).levels
    2
    >>> build_params(LKParams, {"level": 2})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    probdet.errors.InputError: unknown parameter 'level'; valid: eps_px, ... levels, max_iter, min_eig, window_px
    """
    mapping = dict(mapping or {})
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in mapping.items():
        path = f"{where}.{key}" if where else key
        if key not in fields:
            raise InputError(f"unknown parameter '{path}'; valid: {', '.join(sorted(fields))}")
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, Mapping):
                raise InputError(f"parameter '{path}' must be a mapping")
            inner = getattr(base, key) if base is not None else _field_default(fields[key])
            kwargs[key] = build_params(hint, value, where=path, base=inner)
        else:
            kwargs[key] = _coerce(value, hint, path)
    try:
        return dataclasses.replace(base, **kwargs) if base is not None else cls(**kwargs)
    except InputError as exc:
        raise InputError(f"{where + ': ' if where else ''}{exc.problem}", where=exc.where) from None


def _field_default(f: dataclasses.Field) -> Any:
    """The default instance of dataclass field ``f``, or None without one."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def _coerce(value: Any, hint: Any, path: str) -> Any:
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"parameter '{path}' must be a number, got {value!r}{_yaml_number_hint(value)}")
        if not math.isfinite(float(value)):
            raise InputError(f"parameter '{path}' must be finite, got {value!r}")
        if abs(value) > MAX_FLOAT:
            raise InputError(f"parameter '{path}' must be at most {MAX_FLOAT:g} in magnitude, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"parameter '{path}' must be an integer, got {value!r}{_yaml_number_hint(value)}")
        if abs(value) > MAX_INT:
            raise InputError(f"parameter '{path}' must be at most {MAX_INT} in magnitude, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise InputError(f"parameter '{path}' must be true or false, got {value!r}")
        return value
    if typing.get_origin(hint) is typing.Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise InputError(f"parameter '{path}' must be one of {', '.join(map(str, choices))}, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise InputError(f"parameter '{path}' must be a string, got {value!r}")
        return value
    return value


def _yaml_number_hint(value: Any) -> str:
    """A hint for text that is a number to Python but not to YAML 1.1, whose e-notation needs a dot and a
    signed exponent (``1.0e-1``, ``2.5e+3``; ``1e-1`` and ``2.5e3`` are text), or that is quoted."""
    if not isinstance(value, str):
        return ""
    if re.fullmatch(r"\s*[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+\s*", value):
        return " (YAML reads e-notation as a number only with a dot and a signed exponent: 1.0e-1, 2.5e+3)"
    try:
        float(value)
    except ValueError:
        return ""
    return " (text, not a number: write it without quotes)"


def params_to_mapping(params: Any) -> dict[str, Any]:
    """Plain nested mapping of a parameter dataclass (for writing resolved configs).

    A class whose config keys are not its fields (its fields are groups of flat keys) says so with a
    ``to_mapping()`` method, which gives the mapping its config takes back.
    """
    to_mapping = getattr(params, "to_mapping", None)
    return to_mapping() if callable(to_mapping) else dataclasses.asdict(params)
