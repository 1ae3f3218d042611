"""The one exception hierarchy of lola-sim (planners and simulator share it)."""

from __future__ import annotations

from collections.abc import Iterable


class LolaSimError(Exception):
    """Base class of every error lola-sim raises on purpose.

    Every one pickles (a process pool's worker sends it back to the main process): as its message and
    attributes, whatever its own ``__init__`` takes (``WriteError(path, reason)`` came back as
    ``TypeError: missing 1 required positional argument`` and broke the pool).
    """

    def __reduce__(self):
        return _rebuild, (type(self), self.args, self.__dict__)


def _rebuild(cls: type[LolaSimError], args: tuple, state: dict) -> LolaSimError:
    """The error :meth:`LolaSimError.__reduce__` pickled, without calling its ``__init__``."""
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class ModelError(LolaSimError):
    """The MJCF model lacks something the code relies on (a joint, site, body or keyframe)."""

    def __init__(self, path: str, what: str, name: str, available: Iterable[str] = (), problem: str = ""):
        """``problem``: what is wrong when no name is missing (the message is then ``path: problem``)."""
        self.path, self.what, self.name = path, what, name
        self.available = sorted(available)
        hint = f"; available: {', '.join(self.available)}" if self.available else ""
        super().__init__(f"{path}: {problem}" if problem else f"{path}: no {what} named '{name}'{hint}")


class ScenarioError(LolaSimError):
    """A scenario file is malformed: names the file, the field and what is allowed."""

    def __init__(self, file: str, field: str, problem: str, allowed: str | None = None):
        self.file, self.field, self.problem, self.allowed = file, field, problem, allowed
        msg = f"{file}: field '{field}': {problem}"
        if allowed:
            msg += f" (allowed: {allowed})"
        super().__init__(msg)


class UnknownScenario(LolaSimError):
    """A scenario name that no shipped or given file provides."""

    def __init__(self, name: str, available: Iterable[str]):
        self.name, self.available = name, sorted(available)
        super().__init__(f"unknown scenario '{name}'; available: {', '.join(self.available)}")


class UnknownMethod(LolaSimError):
    """A torso-height strategy name that is not registered."""

    def __init__(self, name: str, available: Iterable[str]):
        self.name, self.available = name, sorted(available)
        super().__init__(f"unknown torso-height method '{name}'; available: {', '.join(self.available)}")


class UnknownRobot(LolaSimError):
    """A robot name that :mod:`planners.robots` does not register."""

    def __init__(self, name: str, available: Iterable[str]):
        self.name, self.available = name, sorted(available)
        super().__init__(f"unknown robot '{name}'; available: {', '.join(self.available)}")


class PlanningError(LolaSimError):
    """The planning cycle could not produce a pattern."""


class InfeasibleStep(PlanningError):
    """A step the kinematics cannot reach, with the step index and the time [s] where it fails."""

    def __init__(self, step: int, t: float, reason: str, **values: float):
        self.step, self.t, self.reason, self.values = step, t, reason, values
        extra = "".join(f", {k}={v:.4g}" for k, v in values.items())
        super().__init__(f"step {step} infeasible at t={t:.3f} s: {reason}{extra}")


class IKNotConverged(PlanningError):
    """Inverse kinematics did not reach its tolerance; keeps the residual and the time [s]."""

    def __init__(self, t: float, residual: float, iterations: int, task: str = "pose"):
        self.t, self.residual, self.iterations, self.task = t, residual, iterations, task
        super().__init__(
            f"IK did not converge at t={t:.3f} s: {task} residual {residual:.3g} "
            f"after {iterations} iterations"
        )


class TerrainError(LolaSimError):
    """A terrain that cannot be built into a scene (for example two boxes with one name)."""

    def __init__(self, box: str, problem: str):
        self.box, self.problem = box, problem
        super().__init__(f"terrain box '{box}': {problem}")


class ConfigError(LolaSimError, ValueError):
    """A bad configuration field or option, or a bad argument of a function of the API; the message names
    the config (or function), the field (or argument) and what is allowed.

    Also a ``ValueError`` (a bad value), so that code catching either sees it."""

    def __init__(self, config: str, field: str, problem: str, allowed: str | None = None):
        self.config, self.field, self.problem, self.allowed = config, field, problem, allowed
        msg = f"{config}: '{field}': {problem}"
        if allowed:
            msg += f" (allowed: {allowed})"
        super().__init__(msg)


class NumericalError(LolaSimError, ValueError):
    """A computation met a value it cannot go on from (a non-finite IK task error, a ZMP without vertical
    force); the message says what and, where there is one, the time [s]. Also a ``ValueError``."""


class UsageError(LolaSimError, RuntimeError):
    """An object used out of order (a controller, estimator or loop stepped before its reset); the message
    names the method and what has to come first. Also a ``RuntimeError``."""


class ReadError(LolaSimError):
    """A file that cannot be read as what it should be (a recording, a result file, a README section):
    names the file and the problem."""

    def __init__(self, path: str, problem: str):
        self.path, self.problem = path, problem
        super().__init__(f"{path}: {problem}")


class OutputPathError(LolaSimError):
    """An output path that cannot be written, found before a run starts (a folder, a path below a file, a
    folder without write permission, the same file for two outputs): names the option, the path and why."""

    def __init__(self, option: str, path: str, problem: str):
        self.option, self.path, self.problem = option, path, problem
        super().__init__(f"{option} {path!r}: {problem}")


class WriteError(LolaSimError):
    """A file could not be written while or after a run (disk full, I/O error): names the file and the
    reason; :attr:`result` keeps the run's result when there is one, so that it can still be saved."""

    def __init__(self, path: str, reason: str, result: object = None):
        self.path, self.reason, self.result = path, reason, result
        super().__init__(f"could not write {path}: {reason}")


class SimulationError(LolaSimError):
    """MuJoCo could not step the simulation (a MuJoCo error, or an unstable simulation that MuJoCo reset):
    keeps the simulated time [s] of the tick and MuJoCo's message."""

    def __init__(self, t: float, message: str):
        self.t, self.mujoco_message = t, message
        super().__init__(message)
