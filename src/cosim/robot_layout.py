"""The variables a robot exchanges, declared once: Ugv.fmu, the plant's tether anchors, the controller's
measurements and commands, Profile.fmu and the scenarios' templates all name them from here.

Robot i is the component ``ugv{i}`` (``robot_name``). The FMUs on the other side of it (BalloonPlant, Mpc,
Profile) name its variables ``ugv{i}.FIELD`` with the FIELD the robot itself uses, so a scenario connects a
robot to each of them with one name-matching template per direction (orchestrator.templates):

    match = "ugv{i}.* -> mpc.ugv{i}.*"            # MOTION: the robot's odometry to the controller
    match = "mpc.ugv{i}.* -> ugv{i}.*"            # COMMAND: the controller's command to the robot
    match = "ugv{i}.true_* -> plant.ugv{i}.*"     # ANCHOR fields of the robot's TRUE_PREFIX motion ...
    match = "ugv{i}.applied_* -> plant.ugv{i}.*"  # ... and of its APPLIED_PREFIX (saturated) accelerations
"""

from __future__ import annotations

#: A robot's pose and velocity: x, y [m], heading theta [rad], inertial vx, vy [m/s], yaw rate omega [rad/s]
#: (the robot's odometry outputs; the controller's measurement of each robot).
MOTION: tuple[str, ...] = ("x", "y", "theta", "vx", "vy", "omega")
#: A robot's command: inertial accelerations ax, ay [m/s^2] and yaw acceleration alpha [rad/s^2].
COMMAND: tuple[str, ...] = ("ax", "ay", "alpha")
#: The motion of a robot that its tether's anchor follows on the plant: position, velocity, acceleration.
ANCHOR: tuple[str, ...] = ("x", "y", "vx", "vy", "ax", "ay")
#: The SI unit of each field of MOTION and COMMAND (the FMUs' unit names).
UNITS: dict[str, str] = {"x": "m", "y": "m", "theta": "rad", "vx": "m/s", "vy": "m/s", "omega": "rad/s",
                         "ax": "m/s2", "ay": "m/s2", "alpha": "rad/s2"}
#: What each field of COMMAND is, for the FMUs' variable descriptions.
COMMAND_MEANING: dict[str, str] = {"ax": "acceleration, inertial x", "ay": "acceleration, inertial y",
                                   "alpha": "yaw acceleration"}
#: The prefix of a robot's true motion (TRUE_PREFIX + MOTION: its odometry may drift from it).
TRUE_PREFIX = "true_"
#: The prefix of the accelerations a robot applies (APPLIED_PREFIX + COMMAND: the command after its limits).
APPLIED_PREFIX = "applied_"


#: Robot i's name is this prefix and i (1-based).
ROBOT_PREFIX = "ugv"


def robot_name(i: int) -> str:
    """Robot i's component name, and the prefix of its variables on the plant, the controller and Profile."""
    return f"{ROBOT_PREFIX}{i}"


def robot_variables(robots: int, fields: tuple[str, ...]) -> list[str]:
    """``ugv1.F``, ... for every robot 1..``robots`` and every field F of ``fields``, robot by robot."""
    return [f"{robot_name(i)}.{name}" for i in range(1, robots + 1) for name in fields]
