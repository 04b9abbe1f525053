"""From a planned path to ``/control`` commands: stop-and-go (the paper's) and continuous pure pursuit."""

from genie.navigation.control.commands import (
    CONTROL_MODES,
    STOP,
    Command,
    ControlConfig,
    ControlMode,
    bearing_of,
    heading_error,
    lookahead_point,
    odom_to_robot,
    remaining_length,
    robot_to_odom,
    turn_command,
    twist_to_command,
)
from genie.navigation.control.continuous import ContinuousController
from genie.navigation.control.stop_and_go import StopAndGoController

__all__ = [
    "CONTROL_MODES",
    "STOP",
    "Command",
    "ContinuousController",
    "ControlConfig",
    "ControlMode",
    "StopAndGoController",
    "bearing_of",
    "heading_error",
    "lookahead_point",
    "odom_to_robot",
    "remaining_length",
    "robot_to_odom",
    "turn_command",
    "twist_to_command",
]
