"""The robot: its config (docs/robot-config.md), its URDF read and checked, the Pinocchio model with
its legs and sole frames."""

from gaitfix.model.config import RobotConfig, load_config
from gaitfix.model.robot import Robot, load_robot

__all__ = ["Robot", "RobotConfig", "load_config", "load_robot"]
