"""YAML reading with two fixes over PyYAML's defaults.

- Numbers in exponent form without a dot (1e-3, 5E+2) are floats, as in YAML 1.2 and as users write
  them; PyYAML's YAML 1.1 resolver would leave them strings.
- A key repeated in one mapping is an error instead of silently keeping the last value.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

from ..errors import ScenarioError

_FLOAT = re.compile(r"""^(?:
     [-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)


class Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats and duplicate-key detection."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise ScenarioError(f"duplicate key '{key}' (line {key_node.start_mark.line + 1})")
            seen.add(key)
        return super().construct_mapping(node, deep)


Loader.yaml_implicit_resolvers = {k: [r for r in v if r[0] != "tag:yaml.org,2002:float"]
                                  for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def loads(text: str, what: str = "input"):
    """Parse YAML text; syntax errors become one-line ScenarioErrors naming `what`."""
    try:
        return yaml.load(text, Loader=Loader)
    except yaml.reader.ReaderError as exc:  # a NUL or another character YAML does not allow
        char = chr(exc.character) if isinstance(exc.character, int) else exc.character
        raise ScenarioError(f"{what}: character {exc.position + 1}: {char!r} is not allowed in YAML "
                            f"(control characters other than tab and newline are not)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ScenarioError(f"{what}:{where} invalid YAML: {problem}") from None
    except RecursionError:
        raise ScenarioError(f"{what}: invalid YAML: nested too deeply") from None


def load(path: Path):
    """Read and parse a YAML file."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: byte {exc.start + 1} is not UTF-8 text") from None
    try:
        return loads(text, str(path))
    except ScenarioError as exc:
        raise ScenarioError(str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}") from None


def dump(data) -> str:
    """YAML text of plain data, keys in insertion order."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
