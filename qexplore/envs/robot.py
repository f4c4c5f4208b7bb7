"""A Turtlebot 2 of our own: Kobuki base, two velocity-controlled wheels, casters, a Kinect.

PyBullet ships no Turtlebot 2, so the URDF is generated from
[`CorridorConfig`][qexplore.envs.CorridorConfig] and loaded into the env's own client. The robot
moves only through PyBullet's dynamics: each command sets wheel target velocities; the pose is never
reset during a step.
"""

from __future__ import annotations

import math
import os
import tempfile

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from qexplore.envs.config import CorridorConfig

BASE_MASS = 2.4
BASE_HEIGHT = 0.09
BASE_CLEARANCE = 0.015
WHEEL_WIDTH = 0.021
WHEEL_MASS = 0.1
CASTER_RADIUS = 0.012
KINECT_SIZE = (0.064, 0.28, 0.04)


def _inertia_cylinder(mass: float, radius: float, length: float) -> str:
    ixx = mass * (3 * radius**2 + length**2) / 12
    return (
        f'<inertia ixx="{ixx:.6g}" iyy="{ixx:.6g}" izz="{mass * radius**2 / 2:.6g}" '
        'ixy="0" ixz="0" iyz="0"/>'
    )


def turtlebot_urdf(config: CorridorConfig) -> str:
    """The URDF text of the robot for ``config`` (base frame at axle height)."""
    r, rw, sep = config.base_radius, config.wheel_radius, config.wheel_separation
    base_z = BASE_CLEARANCE + BASE_HEIGHT / 2 - rw
    mast_top = config.camera_height - KINECT_SIZE[2] / 2 - rw
    kinect_x = config.camera_forward - KINECT_SIZE[0] / 2
    kinect_z = config.camera_height - rw
    caster_z = CASTER_RADIUS - rw
    wheel = _inertia_cylinder(WHEEL_MASS, rw, WHEEL_WIDTH)
    links = []
    for side, y in (("left", sep / 2), ("right", -sep / 2)):
        links.append(f"""
  <link name="wheel_{side}">
    <inertial><mass value="{WHEEL_MASS}"/>{wheel}</inertial>
    <collision><origin rpy="{math.pi / 2} 0 0"/>
      <geometry><cylinder radius="{rw}" length="{WHEEL_WIDTH}"/></geometry></collision>
    <visual><origin rpy="{math.pi / 2} 0 0"/>
      <geometry><cylinder radius="{rw}" length="{WHEEL_WIDTH}"/></geometry></visual>
  </link>
  <joint name="wheel_{side}_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_{side}"/>
    <origin xyz="0 {y} 0"/><axis xyz="0 1 0"/>
  </joint>""")
    for name, x in (("front", r * 0.65), ("back", -r * 0.65)):
        links.append(f"""
  <link name="caster_{name}">
    <inertial><mass value="0.01"/>
      <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><sphere radius="{CASTER_RADIUS}"/></geometry></collision>
  </link>
  <joint name="caster_{name}_joint" type="fixed">
    <parent link="base_link"/><child link="caster_{name}"/><origin xyz="{x} 0 {caster_z}"/>
  </joint>""")
    return f"""<?xml version="1.0"?>
<robot name="turtlebot2">
  <link name="base_link">
    <inertial><origin xyz="0 0 {base_z}"/><mass value="{BASE_MASS}"/>
      {_inertia_cylinder(BASE_MASS, r, BASE_HEIGHT)}</inertial>
    <collision><origin xyz="0 0 {base_z}"/>
      <geometry><cylinder radius="{r}" length="{BASE_HEIGHT}"/></geometry></collision>
    <visual><origin xyz="0 0 {base_z}"/>
      <geometry><cylinder radius="{r}" length="{BASE_HEIGHT}"/></geometry></visual>
    <visual><origin xyz="-0.05 0 {(base_z + BASE_HEIGHT / 2 + mast_top) / 2}"/>
      <geometry><cylinder radius="0.012" length="{mast_top - base_z - BASE_HEIGHT / 2}"/>
      </geometry></visual>
    <visual><origin xyz="{kinect_x} 0 {kinect_z}"/>
      <geometry><box size="{KINECT_SIZE[0]} {KINECT_SIZE[1]} {KINECT_SIZE[2]}"/></geometry>
    </visual>
  </link>{"".join(links)}
</robot>
"""


class Turtlebot:
    """The robot inside one PyBullet client.

    Args:
        client: The env's own PyBullet client.
        config: Robot geometry and speeds.
    """

    def __init__(self, client: BulletClient, config: CorridorConfig) -> None:
        self._client = client
        self._config = config
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="qexplore_turtlebot_")
        try:
            with os.fdopen(fd, "w") as handle:
                handle.write(turtlebot_urdf(config))
            self.body = client.loadURDF(path, basePosition=[0, 0, config.wheel_radius])
        finally:
            os.unlink(path)
        joints = {
            client.getJointInfo(self.body, j)[1].decode(): j
            for j in range(client.getNumJoints(self.body))
        }
        self._wheels = [joints["wheel_left_joint"], joints["wheel_right_joint"]]
        # Casters slide freely; only the driven wheels grip the floor.
        for name in ("caster_front_joint", "caster_back_joint"):
            client.changeDynamics(
                self.body,
                joints[name],
                lateralFriction=0.0,
                rollingFriction=0.0,
                spinningFriction=0.0,
            )
        for j in self._wheels:
            client.changeDynamics(self.body, j, lateralFriction=1.0)
        # Default joint motors would brake the wheels; turn them off and drive them ourselves.
        client.setJointMotorControlArray(
            self.body, self._wheels, client.VELOCITY_CONTROL, targetVelocities=[0, 0], forces=[0, 0]
        )

    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the robot at rest at a pose (only between episodes, never during a step)."""
        c = self._client
        c.resetBasePositionAndOrientation(
            self.body, [x, y, self._config.wheel_radius], c.getQuaternionFromEuler([0, 0, yaw])
        )
        c.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        for j in self._wheels:
            c.resetJointState(self.body, j, 0.0, 0.0)

    def drive(self, linear: float, angular: float) -> None:
        """Set wheel target velocities for a body velocity (m/s, rad/s, ROS convention)."""
        cfg = self._config
        half = cfg.wheel_separation / 2
        left = (linear - angular * half) / cfg.wheel_radius
        right = (linear + angular * half) / cfg.wheel_radius
        self._client.setJointMotorControlArray(
            self.body,
            self._wheels,
            self._client.VELOCITY_CONTROL,
            targetVelocities=[left, right],
            forces=[5.0, 5.0],
        )

    def pose(self) -> tuple[np.ndarray, tuple[tuple[float, ...], tuple[float, ...]]]:
        """Return (x, y, yaw) as float32 and the base orientation quaternion."""
        pos, quat = self._client.getBasePositionAndOrientation(self.body)
        x, y, z, w = quat
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return np.array([pos[0], pos[1], yaw], dtype=np.float32), (pos, quat)
