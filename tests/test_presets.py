"""ROS 2 presets: sensor_msgs/Imu and nav_msgs/Odometry mapped with one line each, their
forward-left-up / east-north-up frames turned into the flight table's forward-right-down /
north-east-down; on a written IMU record of known attitude and rates, and on a real robot's
odometry (the heading against the track over the ground, the yaw rate against the heading)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.writer import Writer
from scipy.spatial.transform import Rotation

from flightlog import ChannelMapError, read_flight
from flightlog.channel_map import channel_map_from_dict
from tools.recordings import ROS2_HEADER_DEFINITIONS

SHARED = Path(__file__).resolve().parents[2] / "shared" / "flight-data" / "mcap"
TURTLEBOT = SHARED / "ros2_nav2_turtlebot_sim.mcap"
G = 9.80665
IMU = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
""" + ROS2_HEADER_DEFINITIONS
# body axes forward-left-up against forward-right-down, earth east-north-up against north-east-down
FLU_FROM_FRD = np.diag([1.0, -1.0, -1.0])
ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def write_imu(path: Path, euler: tuple[float, float, float], rates_frd: np.ndarray) -> None:
    """Two seconds at 100 Hz of an IMU at rest in attitude ``euler`` (phi, theta, psi [rad],
    aerospace), its gyros reading ``rates_frd`` (p, q, r [rad/s]), all in ROS frames."""
    ned_from_frd = Rotation.from_euler("ZYX", euler[::-1]).as_matrix()
    enu_from_flu = ENU_FROM_NED @ ned_from_frd @ FLU_FROM_FRD.T
    x, y, z, w = Rotation.from_matrix(enu_from_flu).as_quat()
    force_flu = enu_from_flu.T @ np.array([0.0, 0.0, G])  # at rest: the ground pushes up
    rates_flu = FLU_FROM_FRD @ rates_frd
    with path.open("wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef("sensor_msgs/msg/Imu", IMU)
        for index in range(200):
            stamp = 1_700_000_000 * 10**9 + index * 10**7
            vector = lambda v: dict(zip("xyz", map(float, v), strict=True))  # noqa: E731
            writer.write_message("/imu/data", schema, {
                "header": {"stamp": {"sec": stamp // 10**9, "nanosec": stamp % 10**9},
                           "frame_id": "imu"},
                "orientation": {"x": x, "y": y, "z": z, "w": w},
                "orientation_covariance": [0.0] * 9,
                "angular_velocity": vector(rates_flu), "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": vector(force_flu),
                "linear_acceleration_covariance": [0.0] * 9,
            }, log_time=stamp, publish_time=stamp)
        writer.finish()


def test_imu_preset_gives_aerospace_attitude_rates_and_specific_force(tmp_path):
    phi, theta, psi = np.radians([10.0, 5.0, 60.0])
    rates = np.array([0.1, -0.2, 0.3])
    write_imu(tmp_path / "imu.mcap", (phi, theta, psi), rates)
    mapping = channel_map_from_dict({"presets": {"/imu/data": "ros2-imu"}})
    with pytest.warns(UserWarning, match="constant"):  # at rest
        table = read_flight(tmp_path / "imu.mcap", mapping).to_pandas()
    assert np.allclose(table[["phi", "theta", "psi"]].median(), [phi, theta, psi], atol=1e-9)
    assert np.allclose(table[["p", "q", "r"]].median(), rates, atol=1e-12)
    # specific force at rest in body axes (Padfield 2007, Eq. 3.xx): g sin(theta),
    # -g sin(phi) cos(theta), -g cos(phi) cos(theta)
    expected = G * np.array([np.sin(theta), -np.sin(phi) * np.cos(theta),
                             -np.cos(phi) * np.cos(theta)])
    assert np.allclose(table[["ax", "ay", "az"]].median(), expected, atol=1e-9)


def test_a_signal_the_map_names_takes_the_place_of_the_presets():
    mapping = channel_map_from_dict({
        "presets": {"/imu/data": "ros2-imu"},
        "signals": {"r": {"topic": "/gyro", "field": "z", "unit": "deg/s"}}})
    assert (mapping.signals["r"].topic, mapping.signals["r"].unit) == ("/gyro", "deg/s")
    assert mapping.signals["q"].scale == -1.0 and mapping.signals["p"].scale == 1.0
    assert mapping.signals["attitude"].attitude == "quaternion-enu"


def test_two_presets_giving_one_signal_and_an_unknown_preset_are_errors():
    with pytest.raises(ChannelMapError, match=r"signal p comes from both '/imu' \(ros2-imu\) "
                                              r"and '/odom' \(ros2-odometry\)"):
        channel_map_from_dict({"presets": {"/imu": "ros2-imu", "/odom": "ros2-odometry"}})
    with pytest.raises(ChannelMapError, match="unknown preset 'ros2-gps'"):
        channel_map_from_dict({"presets": {"/fix": "ros2-gps"}})


@pytest.mark.skipif(not TURTLEBOT.exists(), reason="shared flight data not beside the checkout")
def test_odometry_preset_on_a_real_robot_heads_along_its_track():
    mapping = channel_map_from_dict({
        "presets": {"/odom": "ros2-odometry"},
        "signals": {"east": {"topic": "/odom", "field": "pose.pose.position.x", "unit": "m"},
                    "north": {"topic": "/odom", "field": "pose.pose.position.y", "unit": "m"}}})
    with pytest.warns(UserWarning):  # v, w, p, q, phi, theta are zero: a robot on the floor
        table = read_flight(TURTLEBOT, mapping).to_pandas()
    assert (table[["phi", "theta", "p", "q"]].abs().max() < 1e-12).all()
    step = np.gradient(table["time"].to_numpy())
    east = np.gradient(table["east"].to_numpy()) / step
    north = np.gradient(table["north"].to_numpy()) / step
    moving = (table["u"] > 0.2) & (np.hypot(east, north) > 0.2)
    assert moving.sum() > 2000  # of 2710 samples
    # the heading is the direction of the track over the ground (measured: 0.004 deg median,
    # 0.036 deg at the 95th percentile) and the speed over the ground is u (0.991)
    track = np.arctan2(east, north)
    off = np.degrees(np.abs(np.angle(np.exp(1j * (track - table["psi"])))))[moving]
    assert np.median(off) < 0.015 and np.percentile(off, 95) < 0.11
    assert np.median((np.hypot(east, north) / table["u"])[moving]) == pytest.approx(0.991,
                                                                                   abs=0.01)
    # the yaw rate integrates to the heading up to the record's first gap (measured: 0.267
    # rad turned, rms difference 0.0013 rad)
    time, r, psi = table["time"].to_numpy(), table["r"].to_numpy(), table["psi"].to_numpy()
    turned = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(time))])
    finite = np.isfinite(turned)
    assert psi[finite][-1] - psi[0] == pytest.approx(turned[finite][-1], abs=0.004)
    assert psi[finite][-1] - psi[0] == pytest.approx(0.267, abs=0.01)
    assert np.sqrt(np.mean((psi - psi[0] - turned)[finite] ** 2)) < 0.004
