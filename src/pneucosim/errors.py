"""Domain errors. Each subclasses the builtin it refines, so callers can catch either.

The CLI maps them to exit codes: ScenarioError -> 2 (bad input), SimulationError -> 1. describe()
words any failure on one line for the user, without Python exception class names.
"""
import re

_CLASS_NAME = re.compile(r"\b[A-Z][A-Za-z0-9_]*(?:Error|Exception|Warning): ")


class PneucosimError(Exception):
    """Base class of every error pneucosim raises on purpose."""


class ScenarioError(PneucosimError, ValueError):
    """A scenario, sweep file or override is invalid. The message names the key path."""


class FMUNotFoundError(ScenarioError, FileNotFoundError):
    """An `fmu:` entry names neither a built-in model nor an existing file."""


class OutputExistsError(ScenarioError):
    """The output of a job exists already and the job was not asked to replace it. One policy for
    every job: refused unless overwrite (then replaced whole), or resume for a study or sweep that can
    continue. str() says it in the Python API's words (out, overwrite=True, resume=True); cli_message()
    in the command line's (--out, --overwrite, --resume). template holds {out}, {overwrite}, {resume}."""

    WORDS = {"api": {"out": "out", "overwrite": "overwrite=True", "resume": "resume=True"},
             "cli": {"out": "--out", "overwrite": "--overwrite", "resume": "--resume"}}

    def __init__(self, template: str):
        self.template = template
        super().__init__(template.format(**self.WORDS["api"]))

    def cli_message(self) -> str:
        return self.template.format(**self.WORDS["cli"])


class BuildError(PneucosimError, RuntimeError):
    """Building or post-processing an FMU failed."""


class SimulationError(PneucosimError, RuntimeError):
    """A co-simulation failed after it started; partial results are kept."""


class FMUError(SimulationError):
    """An FMI call returned error or fatal. Names instance, function and simulation time."""

    def __init__(self, instance, function, time, status, log=()):
        detail = f": {log[-1]}" if log else ""
        super().__init__(f"{instance}: {function} failed with status {status} at t={time:.9g}{detail}")
        self.instance, self.function, self.time, self.status, self.log = instance, function, time, status, list(log)


class DivergenceError(SimulationError, ArithmeticError):
    """The state became NaN or infinite (seen by the master or reported by an FMU)."""


class FMUDivergenceError(FMUError, DivergenceError):
    """An FMU call failed because the FMU's state diverged (its log says so)."""


class NoBoundaryError(SimulationError, ValueError):
    """A study found no chattering boundary: no δ chatters (often: a window after the transient too
    short for the chattering rule, which the message then says with its numbers) or every δ does."""


def describe(exc: BaseException) -> str:
    """One line for the user: a domain error's message, else 'unexpected error: <message>'; Python
    class names are left out, also from an FMU's logged message ('ValueError: delta must be > 0')."""
    text = str(exc) if isinstance(exc, PneucosimError) else f"unexpected error: {exc}" if str(exc) \
        else "unexpected error without a message"
    return " ".join(_CLASS_NAME.sub("", text).split())


class StopRequested(PneucosimError):
    """An FMU asked to end the simulation in its step from t (fmi.protocol.FMIInstance.stop_request):
    FMI 2.0's fmi2DoStep(t, h) returned fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) then
    succeeded with true (FMI 2.0 co-simulation, "Retrieving Status Information from the Slave"; the
    exact rule: fmi.instance.FMI2Instance.asks_to_stop), or FMI 3.0's fmi3DoStep succeeded with
    terminateSimulation = true. Not a failure: the master ends the run (cosim/master.py,
    cosim/stops.py); it never reaches the user. completed: the FMU did the whole step before it asked
    (FMI 2.0: its fmi2LastSuccessfulTime is t + h, as the Reference FMU Stair answers; FMI 3.0: always):
    the master completes that step and ends after it; else after the step before."""

    def __init__(self, instance: str, time: float, completed: bool = False):
        super().__init__(f"{instance} asked to stop the simulation at t = {time:.9g} s")
        self.instance, self.time, self.completed = instance, time, completed
