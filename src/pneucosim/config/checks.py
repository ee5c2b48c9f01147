"""Small checking helpers shared by the scenario and sweep parsers.

Every failure is a ScenarioError whose message starts with the key path and says what is allowed.
"""
from __future__ import annotations

import difflib
import math
import re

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
    try:
        value = float(value)
    except OverflowError:
        raise ScenarioError(f"{path}: expected a finite number, got an integer of {len(str(value))} digits") from None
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


def file_name(value, path="name") -> str:
    """A name that becomes a file or folder name: no separator, no '..', no leading dot, no control
    characters (so that a scenario cannot choose where its files go)."""
    text = string(value, path)
    problem = file_name_problem(text)
    if problem:
        raise ScenarioError(f"{path}: {problem}")
    return text


def file_name_problem(text: str) -> str | None:
    if text and not text.startswith(".") and "/" not in text and "\\" not in text \
            and not any(ord(c) < 32 or ord(c) == 127 for c in text):
        return None
    return f"{text!r} is not a plain file name (no /, \\, leading dot or control characters)"


_TYPES = {"float_type": "a number", "int_type": "an integer", "string_type": "a string", "bool_type": "a boolean",
          "list_type": "a list", "dict_type": "a mapping", "model_type": "a mapping", "model_attributes_type": "a mapping",
          "tuple_type": "a list", "literal_error": None}


def from_validation_error(exc, root: str, tags=()) -> ScenarioError:
    """The first error of a pydantic ValidationError as one line: '<dotted key path>: <what is allowed>'."""
    err = exc.errors(include_url=False)[0]
    loc = [part for part in err["loc"] if not (isinstance(part, str) and part.endswith("Signal"))]
    loc = [part for part in loc if not (isinstance(part, str) and "[" in part and "]" in part)]  # validator tags
    if len(loc) >= 3 and loc[0] == "signals" and loc[2] in tags:  # the discriminated union's tag
        del loc[2]
    scalar = False
    while loc and loc[-1] in ("bool", "int", "float", "str"):  # a union of scalar types
        loc, scalar = loc[:-1], True
    kind, value, ctx = err["type"], err.get("input"), err.get("ctx") or {}
    cause = ctx.get("error")
    if isinstance(cause, ScenarioError):
        return ScenarioError(str(cause))
    if scalar:
        what = "a number, boolean or name" if loc and loc[0] == "fmus" else "a number or name"
        message = f"expected {what}, got {type_name(value)}" if not isinstance(value, float) \
            else f"expected a finite number, got {value}"
    elif kind == "union_tag_invalid" or kind == "union_tag_not_found":
        tags = re.findall(r"'([^']*)'", str(ctx.get("expected_tags", "")))
        loc, tag = loc + ["type"], ctx.get("tag")
        message = f"'{tag}' is not allowed{suggest(tag, tags)}; allowed: {', '.join(tags)}" if tag is not None \
            else "required key is missing"
    elif isinstance(cause, UnknownKeyLike):
        loc, message = loc + [cause.key], str(cause)
    elif kind == "missing":
        message = "required key is missing"
    elif kind == "extra_forbidden":
        message = "unknown key"
    elif kind == "literal_error":
        allowed = [a or b for a, b in re.findall(r"'([^']*)'|\b(\d+)\b", str(ctx.get("expected", "")))]
        message = f"{value!r} is not allowed{suggest(value, allowed)}; allowed: {', '.join(allowed)}"
    elif kind in ("finite_number",):
        message = f"expected a finite number, got {value}"
    elif kind == "float_type" and isinstance(value, int) and not isinstance(value, bool):
        message = f"expected a finite number, got an integer of {len(str(abs(value)))} digits"
    elif kind in _TYPES:
        shown = f" {value!r}" if isinstance(value, (str, int, float, bool)) and len(repr(value)) < 60 else ""
        message = f"expected {_TYPES[kind]}, got {type_name(value)}{shown}"
    elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
        bound = next(iter(ctx.values()))
        message = f"must be {op} {bound}, got {value:g}" if isinstance(value, float) else f"must be {op} {bound}, got {value!r}"
    elif kind in ("too_short", "too_long"):
        message = (f"give at least {ctx.get('min_length')} item(s)" if kind == "too_short"
                   else f"give at most {ctx.get('max_length')} item(s)")
    elif kind == "value_error" and cause is not None:
        message = str(cause)
    else:
        message = err["msg"]
    top = not loc or (len(loc) == 1 and kind in ("missing", "extra_forbidden")) or isinstance(cause, UnknownKeyLike) and len(loc) == 1
    return ScenarioError(f"{_dotted(loc, root if top else '')}: {message}".replace("\n", " "))


class UnknownKeyLike(ValueError):
    """A ValueError that names the unknown `key` under the location it is raised at."""

    def __init__(self, key, message):
        super().__init__(message)
        self.key = key


def _dotted(loc, root: str) -> str:
    out = root
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out
