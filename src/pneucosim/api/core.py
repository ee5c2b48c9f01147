"""What every job of the API shares: loading a scenario, checking it before anything is written, the
output policy of the jobs that can resume."""
from __future__ import annotations

from pathlib import Path

from ..config import overrides, yamlio
from ..config import scenario as scenario_mod
from ..config.scenario import Scenario
from ..errors import OutputExistsError, ScenarioError
from ..files import check_target, quoted

ALGORITHMS = ("gauss-seidel", "jacobi")


def load(scenario, set: dict | None = None) -> Scenario:  # noqa: A002 - the keyword users know from --set
    """A validated Scenario from a path, a mapping or a Scenario, with the dotted keys of `set` applied."""
    values = dict(set or {})
    if isinstance(scenario, Scenario):
        return scenario_mod.with_values(scenario, values) if values else scenario
    if isinstance(scenario, (str, Path)):
        path = Path(scenario)
        return _with(yamlio.load(path), values, default_name=path.stem, base_dir=path.parent)
    if isinstance(scenario, dict):
        return _with(scenario, values)
    raise ScenarioError(f"scenario: expected a path, a mapping or a Scenario, got {type(scenario).__name__}")


def _with(raw, values, **where) -> Scenario:
    for key, value in values.items():
        raw = overrides.set_path(raw, key, value)
    return scenario_mod.parse(raw, **where)


def checked(s, fmu_dir, analysis=False):
    """The scenario's cosim.system.Plan: every job checks its input with this before it writes anything
    (ScenarioError naming the item); analysis also maps it onto the loop that the analyses know."""
    from ..cosim import system
    plan = system.plan(s, fmu_dir)
    if analysis:
        from ..analysis.theory import loop
        loop.loop(s, loop.plant_model(s))
    return plan


def refuse_taken(folder: Path, overwrite: bool, store: str, template: str) -> None:
    """The output policy of a job that can resume: an existing folder is refused unless overwrite, and
    one that holds the job's store says so (template: {out}, {folder}, {store}, {resume}, {overwrite})."""
    if folder.is_dir() and (folder / store).exists() and not overwrite:
        raise OutputExistsError(template.replace("{folder}", quoted(folder)).replace("{store}", quoted(folder / store)))
    check_target(folder, overwrite)
