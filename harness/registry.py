"""Lazy registries: a name maps to "module:attribute", imported only when first asked for,
so that the kinematic core runs without importing MuJoCo or fmpy."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

from harness.errors import BackendError


def resolve(registry: Mapping[str, str], name: str, what: str) -> Any:
    """The object registered under `name`; BackendError naming `what` and the choices otherwise."""
    try:
        target = registry[name]
    except KeyError:
        raise BackendError(f"unknown {what} {name!r}; expected one of {', '.join(registry)}") from None
    return load(target, f"{what} {name!r}")


def load(target: str, label: str) -> Any:
    """The attribute named by "module:attribute"; BackendError saying `label` is unavailable otherwise."""
    module_name, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except ImportError as exc:
        raise BackendError(f"{label} is not available: {exc}") from exc
