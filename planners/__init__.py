"""Planning math for the Lola-like biped: walking parameters, foot and torso trajectories, CoM, kinematics.

Never imports mujoco: the simulator side (``lola_sim``) imports this package, not the other way round.
"""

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
from .ik import WholeBodyIK as WholeBodyIK
from .ik_config import IKConfig as IKConfig, IKResult as IKResult
from .ik_targets import IKTargets as IKTargets, targets_from_pattern as targets_from_pattern
from .kinematics import RobotKinematics as RobotKinematics
from .multibody import multibody_zmp as multibody_zmp
from .pattern import Pattern as Pattern, Step as Step, StepCommand as StepCommand
from .robot import RobotDescription as RobotDescription, describe_robot as describe_robot
from .terrain import Terrain as Terrain, TerrainBox as TerrainBox
