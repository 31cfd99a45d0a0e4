"""Walking: the footstep plan, ZMP preview control of the COM, the swing foot."""

from dynstack.walking.footsteps import Footstep, FootstepPlan, plan_footsteps
from dynstack.walking.preview import PreviewGains, preview_gains, preview_trajectory
from dynstack.walking.swing import SwingTrajectory

__all__ = ["Footstep", "FootstepPlan", "PreviewGains", "SwingTrajectory", "plan_footsteps",
           "preview_gains", "preview_trajectory"]
