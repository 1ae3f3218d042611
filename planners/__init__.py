"""Planning math for the Lola-like biped: walking parameters, foot and torso trajectories, CoM, kinematics.

Never imports mujoco: the simulator side (``lola_sim``) imports this package, not the other way round.

Its names load on first use (PEP 562): ``import planners.errors`` or ``from planners import LolaSimError``
imports only what it needs, not the whole planner (the command line starts without NumPy, SciPy or
Pinocchio until a command plans).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .lazy import lazy_exports

#: Public name -> the submodule that defines it.
_EXPORTS = {
    "IKNotConverged": "errors",
    "InfeasibleStep": "errors",
    "LolaSimError": "errors",
    "ModelError": "errors",
    "PlanningError": "errors",
    "ScenarioError": "errors",
    "UnknownMethod": "errors",
    "UnknownScenario": "errors",
    "PatternEvaluation": "evaluation",
    "evaluate_pattern": "evaluation",
    "WholeBodyIK": "ik",
    "IKConfig": "ik_config",
    "IKResult": "ik",
    "IKTargets": "ik_targets",
    "targets_from_pattern": "ik_targets",
    "RobotKinematics": "kinematics",
    "multibody_zmp": "multibody",
    "Pattern": "pattern",
    "Step": "pattern",
    "StepCommand": "pattern",
    "RobotDescription": "robot",
    "describe_robot": "robot",
    "Terrain": "terrain",
    "TerrainBox": "terrain",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())


if TYPE_CHECKING:
    from .errors import (
        IKNotConverged as IKNotConverged,
        InfeasibleStep as InfeasibleStep,
        LolaSimError as LolaSimError,
        ModelError as ModelError,
        PlanningError as PlanningError,
        ScenarioError as ScenarioError,
        UnknownMethod as UnknownMethod,
        UnknownScenario as UnknownScenario,
    )
    from .evaluation import PatternEvaluation as PatternEvaluation, evaluate_pattern as evaluate_pattern
    from .ik import IKResult as IKResult, WholeBodyIK as WholeBodyIK
    from .ik_config import IKConfig as IKConfig
    from .ik_targets import IKTargets as IKTargets, targets_from_pattern as targets_from_pattern
    from .kinematics import RobotKinematics as RobotKinematics
    from .multibody import multibody_zmp as multibody_zmp
    from .pattern import Pattern as Pattern, Step as Step, StepCommand as StepCommand
    from .robot import RobotDescription as RobotDescription, describe_robot as describe_robot
    from .terrain import Terrain as Terrain, TerrainBox as TerrainBox
