"""The effective configuration: built-in defaults merged with a user TOML file.

Defaults live in ``kinsreplay/config_defaults/<section>.toml``, one file per top-level section
(sensor specifications, filter tuning, limits).  A user file may override any subset of them;
an unknown section or key, or a value of the wrong type, is a :class:`ConfigError` naming the
key.  Units follow the key suffix (``_dph`` deg/h, ``_s`` seconds, ``_m`` metres, ...).
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from kinsreplay.errors import ConfigError

Config = dict[str, Any]


def default_config() -> Config:
    """The built-in defaults (the KINS sensor set and the filters' tuning), a fresh copy."""
    return copy.deepcopy(_defaults())


_DEFAULTS: Config | None = None


def _defaults() -> Config:
    global _DEFAULTS
    if _DEFAULTS is None:
        merged: Config = {}
        folder = resources.files("kinsreplay") / "config_defaults"
        for entry in sorted(folder.iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".toml"):
                merged[entry.name[: -len(".toml")]] = tomllib.loads(entry.read_text())
        _DEFAULTS = merged
    return _DEFAULTS


def load_config(path: str | Path | None = None, overrides: Config | None = None) -> Config:
    """Defaults, then the TOML file at ``path`` (if any), then ``overrides`` (a nested dict)."""
    config = default_config()
    if path is not None:
        p = Path(path)
        try:
            user = tomllib.loads(p.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{p}: configuration file not found") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{p}: not valid TOML: {exc}") from None
        _merge(config, user, str(p), [])
    if overrides:
        _merge(config, overrides, "options", [])
    return config


def _merge(base: Config, user: Config, origin: str, where: list[str]) -> None:
    for key, value in user.items():
        dotted = ".".join([*where, key])
        if key not in base:
            known = ", ".join(sorted(base)) or "none"
            raise ConfigError(f"{origin}: unknown configuration key '{dotted}' (known here: {known})")
        current = base[key]
        if isinstance(current, dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{origin}: '{dotted}' must be a table")
            _merge(current, value, origin, [*where, key])
            continue
        base[key] = _coerce(current, value, origin, dotted)


def _coerce(current: Any, value: Any, origin: str, dotted: str) -> Any:
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{origin}: '{dotted}' must be true or false, got {value!r}")
        return value
    if isinstance(current, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{origin}: '{dotted}' must be a number, got {value!r}")
        return float(value)
    if isinstance(current, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{origin}: '{dotted}' must be an integer, got {value!r}")
        return value
    if isinstance(current, str):
        if not isinstance(value, str):
            raise ConfigError(f"{origin}: '{dotted}' must be a string, got {value!r}")
        return value
    if isinstance(current, list):
        if not isinstance(value, list):
            raise ConfigError(f"{origin}: '{dotted}' must be a list, got {value!r}")
        return value
    return value


def dump_config(config: Config) -> str:
    """The configuration as TOML text (for ``config show`` and the MCAP metadata)."""
    import tomli_w

    return tomli_w.dumps(config)
