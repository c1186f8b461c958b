"""Typed dataclass configs: loading from YAML / dicts, and the checks every config shares.

Each concern (scene, ball physics, world, launcher, DMP, ...) defines one frozen dataclass next to the
code that uses it. This module only knows how to build such a dataclass from plain data (nested dicts,
lists, numbers, strings) and back, and rejects unknown keys and wrongly typed values with an error that
names the field.

    cfg = load_yaml(WorldConfig, "world.yaml")
    cfg = from_dict(WorldConfig, {"mode": "event", "event": {"time_step": 0.002}})

An unknown key is an error naming its whole path (e.g. `unknown field WorldConfig.ball.drag_coefficent;
valid fields of WorldConfig.ball are [...]`); the root's name is `where` (the Scenario loader calls it
`scenario`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from tabletennis.errors import ConfigError

T = TypeVar("T")


def from_dict(cls: type[T], data: Any, *, where: str | None = None) -> T:
    """Builds the dataclass `cls` from `data` (a mapping), recursively; missing keys take defaults."""
    where = where or cls.__name__
    if isinstance(data, cls):
        return data
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of fields, got {type(data).__name__} {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields), key=str)
    if unknown:
        paths = ", ".join(f"{where}.{k}" for k in unknown)
        raise ConfigError(f"unknown field{'s' if len(unknown) > 1 else ''} {paths}; valid fields "
                          f"of {where} are {sorted(fields)}")
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _convert(hints[name], value, f"{where}.{name}")
    try:
        return cls(**kwargs)
    except TypeError as e:  # a required field without default
        raise ConfigError(f"{where}: {e}") from e


def to_dict(obj: Any) -> Any:
    """The plain-data form of a config (for YAML dumps and result records)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, (tuple, list)):
        return [to_dict(v) for v in obj]
    return obj


def load_yaml(cls: type[T], path: str | Path) -> T:
    """Loads the dataclass `cls` from a YAML file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    with path.open() as f:
        try:
            data = yaml.safe_load(f)
        except yaml.YAMLError as e:
            raise ConfigError(f"config file {str(path)!r} is not valid YAML: {e}") from e
    try:
        return from_dict(cls, data, where=cls.__name__)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None


def _convert(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(a, value, where)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError(f"{where}: {value!r} matches none of {args}: {errors}")
    if dataclasses.is_dataclass(tp):
        return from_dict(tp, value, where=where)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        if isinstance(value, tp):
            return value
        try:
            return tp(value)
        except ValueError:
            raise ConfigError(
                f"{where}: {value!r} is not one of {[m.value for m in tp]}") from None
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}: {value!r}")
        return tuple(_convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


# Checks used in configs' __post_init__ -------------------------------------------------------------

def require_positive(owner: str, **values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{owner}.{name} must be a positive finite number, got {v!r}")


def require_nonnegative(owner: str, **values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ConfigError(f"{owner}.{name} must be a non-negative finite number, got {v!r}")


def require_integer(owner: str, name: str, v: int, minimum: int) -> None:
    """An integer (not a bool) of at least `minimum`, else a ConfigError naming it."""
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise ConfigError(f"{owner}.{name} must be an integer >= {minimum}, got {v!r}")


def require_in_range(owner: str, name: str, v: float, lo: float, hi: float) -> None:
    if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
        raise ConfigError(f"{owner}.{name} must lie in [{lo}, {hi}], got {v!r}")
