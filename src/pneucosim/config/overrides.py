"""Dotted overrides of a scenario mapping: `--set KEY=VALUE` and the keys of sweeps and studies.

The first component of a key is a section of the scenario (SECTIONS) or an instance name, so that
`controller.delta=10` means fmus.controller.parameters.delta. Values are read as YAML (1e-3 is a float).
Works on plain mappings, before validation: config.scenario.parse validates the result.
"""
from __future__ import annotations

import copy
from typing import Any

from ..errors import ScenarioError
from . import checks as v
from .yamlio import loads

SECTIONS = ("name", "description", "master", "fmus", "connections", "signals", "events", "output",
            "metrics")


def parse_override(item: str) -> tuple[str, Any]:
    """'a.b=1e-3' -> ('a.b', 0.001); the value is read as YAML."""
    key, eq, text = item.partition("=")
    if not eq or not key.strip():
        raise ScenarioError(f"--set {item}: expected KEY=VALUE, e.g. master.step=1e-4")
    return key.strip(), loads(text, f"--set {key}")


def apply_override(raw, item: str):
    """Return a copy of raw with one `KEY=VALUE` override applied (see set_path)."""
    key, value = parse_override(item)
    return set_path(raw, key, value)


def set_path(raw, dotted: str, value):
    """Copy of raw with raw[dotted] = value.

    The first component is a section (master, output, ...) or an instance name, in which case
    `plant.M0` means fmus.plant.parameters.M0. Keys that themselves contain dots (signal targets such
    as `controller.r`) are matched longest first: `signals.controller.r.amplitude`.
    """
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a mapping at the top level")
    raw = copy.deepcopy(raw)
    parts = dotted.split(".")
    if parts[0] not in SECTIONS:
        if parts[0] not in (raw.get("fmus") or {}) or len(parts) < 2:
            raise ScenarioError(f"--set {dotted}: '{parts[0]}' is neither a section "
                                f"({', '.join(SECTIONS)}) nor an instance in fmus"
                                f"{v.suggest(parts[0], list(raw.get('fmus') or {}) + list(SECTIONS))}")
        parts = ["fmus", parts[0], "parameters", ".".join(parts[1:])]
    node = raw
    while len(parts) > 1 and ".".join(parts) not in node:
        n = next((n for n in range(len(parts) - 1, 0, -1) if ".".join(parts[:n]) in node), 1)
        key, parts = ".".join(parts[:n]), parts[n:]
        if node.get(key) is None:
            node[key] = {}
        if not isinstance(node[key], dict):
            raise ScenarioError(f"--set {dotted}: '{key}' holds {v.type_name(node[key])}, not a mapping")
        node = node[key]
    parts = [".".join(parts)]
    node[parts[0]] = value
    return raw
