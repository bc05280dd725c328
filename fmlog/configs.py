"""Frozen dataclass configs to and from JSON-able dicts: the one converter.

Recorded with every run (`config.json`, read back by replay) and stored in every checkpoint
(`ModelConfig`); nested dataclass fields and tuples (JSON lists) come back as they were.
"""

from __future__ import annotations

import dataclasses
import typing

from fmlog.errors import ConfigError


def to_dict(config) -> dict:
    """A (nested) frozen dataclass config as plain JSON-able values."""
    return dataclasses.asdict(config)


def from_dict(cls, data: dict, where: str = "config"):
    """Rebuild dataclass `cls` from `to_dict` output; unknown keys are a ConfigError naming them."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected an object for {cls.__name__}, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {unknown} for {cls.__name__}; allowed: {sorted(fields)}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        hint = hints.get(name)
        if dataclasses.is_dataclass(hint):
            value = from_dict(hint, value, f"{where}.{name}")
        elif isinstance(value, list):
            value = _tuplify(value)
        kwargs[name] = value
    return cls(**kwargs)


def _tuplify(value):
    return tuple(_tuplify(v) for v in value) if isinstance(value, list) else value
