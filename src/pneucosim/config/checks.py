"""Small checking helpers shared by the scenario and sweep parsers.

Every failure is a ScenarioError whose message starts with the key path and says what is allowed.
"""
from __future__ import annotations

import difflib
import math

from ..errors import ScenarioError


def type_name(value) -> str:
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean", int: "a number",
            float: "a number", type(None): "nothing (null)"}.get(type(value), type(value).__name__)


def suggest(name, choices) -> str:
    """' (did you mean 'x'?)' for a close match, else ''."""
    choices = [str(c) for c in choices]
    close = [c for c in choices if c.startswith(str(name))] or \
        difflib.get_close_matches(str(name), choices, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def mapping(value, path, allowed, required=()) -> dict:
    """A dict whose keys are all in `allowed` and include `required`."""
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: expected a mapping, got {type_name(value)}")
    for key in value:
        if key not in allowed:
            raise ScenarioError(f"{path}.{key}: unknown key{suggest(key, allowed)}; "
                                f"allowed: {', '.join(allowed)}")
    for key in required:
        if key not in value:
            raise ScenarioError(f"{path}.{key}: required key is missing")
    return value


def number(value, path, *, positive=False, nonnegative=False) -> float:
    """A finite int or float (not a bool), optionally > 0 or >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{path}: expected a number, got {type_name(value)} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f"{path}: expected a finite number, got {value}")
    if positive and not value > 0:
        raise ScenarioError(f"{path}: must be > 0, got {value:g}")
    if nonnegative and value < 0:
        raise ScenarioError(f"{path}: must be >= 0, got {value:g}")
    return value


def string(value, path, choices=None) -> str:
    """A string, optionally one of `choices`."""
    if not isinstance(value, str):
        raise ScenarioError(f"{path}: expected a string, got {type_name(value)} {value!r}")
    if choices is not None and value not in choices:
        raise ScenarioError(f"{path}: '{value}' is not allowed{suggest(value, choices)}; "
                            f"allowed: {', '.join(choices)}")
    return value


def sequence(value, path) -> list:
    """A list."""
    if not isinstance(value, list):
        raise ScenarioError(f"{path}: expected a list, got {type_name(value)}")
    return value


def varref(value, path) -> tuple[str, str]:
    """'instance.variable' split at the first dot."""
    text = string(value, path)
    instance, dot, variable = text.partition(".")
    if not dot or not instance or not variable:
        raise ScenarioError(f"{path}: '{text}' is not of the form instance.variable")
    return instance, variable
