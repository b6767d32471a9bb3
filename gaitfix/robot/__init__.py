"""The robot: config, Pinocchio model, leg IK and detailed-model dynamics."""

from gaitfix.robot.config import RobotConfig, load_config
from gaitfix.robot.model import Robot, load_robot

__all__ = ["Robot", "RobotConfig", "load_config", "load_robot"]
