"""The task library: each task returns its rows on (q̈, τ, f) as a ``TaskRows``.

One file per kind of task; trajectories for references in
``dynstack.tasks.trajectories``.
"""

from dynstack.tasks.base import Task, TaskRows
from dynstack.tasks.com import ComTask
from dynstack.tasks.cop import CoPTask
from dynstack.tasks.damping import DampingTask
from dynstack.tasks.effort import EffortRegularization
from dynstack.tasks.force_regularization import ForceRegularization
from dynstack.tasks.gaze import GazeTask
from dynstack.tasks.joint_limits import JointLimits
from dynstack.tasks.momentum import MomentumTask
from dynstack.tasks.posture import PostureTask
from dynstack.tasks.relative_se3 import RelativeSE3Task
from dynstack.tasks.se3 import SE3Task
from dynstack.tasks.self_collision import SelfCollisionAvoidance
from dynstack.tasks.torque_limits import TorqueLimits
from dynstack.tasks.weighted import Weighted

__all__ = [
    "ComTask",
    "CoPTask",
    "DampingTask",
    "EffortRegularization",
    "ForceRegularization",
    "GazeTask",
    "JointLimits",
    "MomentumTask",
    "PostureTask",
    "RelativeSE3Task",
    "SE3Task",
    "SelfCollisionAvoidance",
    "Task",
    "TaskRows",
    "TorqueLimits",
    "Weighted",
]
