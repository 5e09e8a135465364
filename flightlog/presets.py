"""Channel-map presets: the signals of the most common robot messages, one line per topic.

In a channel map::

    [presets]
    "/imu/data" = "ros2-imu"          # sensor_msgs/msg/Imu
    "/odom" = "ros2-odometry"         # nav_msgs/msg/Odometry

ROS messages are in REP 103 frames, body axes forward-left-up and the earth frame east-north-up;
the flight table is in body axes forward-right-down (Padfield). A preset therefore negates the
y and z components of rates, accelerations and velocities, and reads the orientation as an
``attitude = "quaternion-enu"`` entry (:mod:`flightlog.readers.attitude`), giving
``phi theta psi`` against north-east-down. ``Imu.linear_acceleration`` is the specific force
(at rest +9.81 m/s^2 on the up axis: ``az`` = -9.81); ``Odometry.twist`` is in the child
frame, the body. A signal the map names itself under ``[signals.NAME]`` takes the place of the
preset's; two presets giving the same signal are an error naming both.
"""

from __future__ import annotations

from typing import Any

from flightlog.errors import ChannelMapError

_QUATERNION = ("w", "x", "y", "z")  # scalar first, as map entries list a quaternion


def _vector(names: tuple[str, str, str], field: str, unit: str) -> dict[str, dict[str, Any]]:
    """Three signals from ``field.x`` (kept), ``.y`` and ``.z`` (negated: left-up to right-down)."""
    return {name: {"field": f"{field}.{axis}", "unit": unit, **({"scale": -1.0} if axis != "x"
                                                                  else {})}
            for name, axis in zip(names, "xyz", strict=True)}


def _attitude(field: str) -> dict[str, dict[str, Any]]:
    return {"attitude": {"field": [f"{field}.{part}" for part in _QUATERNION],
                         "attitude": "quaternion-enu"}}


PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "ros2-imu": {**_vector(("p", "q", "r"), "angular_velocity", "rad/s"),
                 **_vector(("ax", "ay", "az"), "linear_acceleration", "m/s^2"),
                 **_attitude("orientation")},
    "ros2-odometry": {**_vector(("u", "v", "w"), "twist.twist.linear", "m/s"),
                      **_vector(("p", "q", "r"), "twist.twist.angular", "rad/s"),
                      **_attitude("pose.pose.orientation")},
}


def expand(presets: Any, signals: dict[str, Any]) -> dict[str, Any]:
    """The map's ``[signals]`` tables with the signals of its ``[presets]`` added.

    Raises
    ------
    ChannelMapError
        An unknown preset, or one signal from two presets that the map does not name itself.
    """
    if not isinstance(presets, dict):
        raise ChannelMapError('[presets] must be a table of "TOPIC" = "PRESET" lines')
    added: dict[str, dict[str, Any]] = {}
    origin: dict[str, str] = {}
    for topic, preset in presets.items():
        if preset not in PRESETS:
            raise ChannelMapError(f"[presets] {topic!r}: unknown preset {preset!r} (known: "
                                  f"{', '.join(PRESETS)})")
        for name, entry in PRESETS[preset].items():
            if name in signals:
                continue
            if name in added:
                raise ChannelMapError(
                    f"[presets] signal {name} comes from both {origin[name]} and {topic!r} "
                    f"({preset}): name it under [signals.{name}] to choose")
            added[name] = {"topic": topic, **entry}
            origin[name] = f"{topic!r} ({preset})"
    return {**signals, **added}
