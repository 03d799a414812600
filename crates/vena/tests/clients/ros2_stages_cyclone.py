"""vena's ROS 2 stage controller and robot view against an independent DDS: Eclipse Cyclone DDS's
Python binding (PyPI `cyclonedds`), loopback only, as ros2_cyclone.py (whose CYCLONEDDS_URI,
lo without multicast and unicast discovery of 127.0.0.1, and message types it imports).

1. Cyclone plays a ros2_control joint_trajectory_controller of the five stage joints: their
   sensor_msgs/msg/JointState at 100 Hz on /joint_states, each trajectory_msgs/msg/JointTrajectory
   on /stage_controller/joint_trajectory played linearly to its last point over its
   time_from_start. It checks the trajectory vena sends (the joint names, the pose in m and rad,
   a time to reach it); `vena stages --to ... --json` settles within each axis's accuracy.
2. Cyclone's joint states without stage_pitch: `vena stages` refuses them (exit 2), naming it.
3. `vena ros2` (waiting for a start request) publishes /robot_description (std_msgs/msg/String,
   transient local: Cyclone subscribes seconds after the node is up and still gets the URDF)
   and /tf (tf2_msgs/msg/TFMessage): the URDF's chain, base_link to needle_tip and ft_sensor,
   with the stage joints at the values of Cyclone's joint states.

Usage: python3 ros2_stages_cyclone.py PATH/TO/vena. Every loop is bounded in count and time;
the vena processes are killed at the end, also on a failure. Exit 0 when every check passed.
"""

import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
# Sets CYCLONEDDS_URI (loopback only) before cyclonedds is imported, and declares the types.
import ros2_cyclone as rc  # noqa: E402
from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int32, sequence, uint32  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class JointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
    positions: sequence[float64] = field(default_factory=list)
    velocities: sequence[float64] = field(default_factory=list)
    accelerations: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)
    time_from_start: Duration = field(default_factory=Duration)


@dataclass
class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
    header: rc.Header = field(default_factory=rc.Header)
    joint_names: sequence[str] = field(default_factory=list)
    points: sequence[JointTrajectoryPoint] = field(default_factory=list)


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: rc.Vector3 = field(default_factory=rc.Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: rc.Header = field(default_factory=rc.Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = field(default_factory=list)


JOINTS = ["stage_x", "stage_y", "stage_z", "stage_yaw", "stage_pitch"]
PARK = [0.0, 0.0, 0.02, 0.0, 0.0]
# The paper robot's accuracies: 0.006 mm, 0.06 deg.
ACCURACY = {"x_mm": 0.006, "y_mm": 0.006, "z_mm": 0.006, "yaw_deg": 0.06, "pitch_deg": 0.06}
check = rc.check


class Controller:
    """A joint_trajectory_controller of the stage joints, on Cyclone."""

    def __init__(self, dp, names=JOINTS):
        self.names = names
        self.state = DataWriter(dp, Topic(dp, "rt/joint_states", rc.JointState), qos=rc.SENSOR)
        self.commands = DataReader(
            dp, Topic(dp, "rt/stage_controller/joint_trajectory", JointTrajectory), qos=rc.RELIABLE)
        self.position = list(PARK)
        self.segment = None  # (start time, start position, target, duration)
        self.trajectories = []

    def step(self):
        for t in rc.take_all(self.commands):
            self.trajectories.append(t)
            if t.points and t.joint_names == JOINTS:
                p = t.points[-1]
                duration = p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                self.segment = (time.monotonic(), list(self.position), list(p.positions), duration)
            elif not t.points:
                self.segment = None  # a hold: stay
        if self.segment:
            t0, start, target, duration = self.segment
            k = min(1.0, (time.monotonic() - t0) / max(duration, 1e-3))
            self.position = [a + (b - a) * k for a, b in zip(start, target)]
        names = [n for n in self.names]
        positions = [self.position[JOINTS.index(n)] for n in names]
        self.state.write(rc.JointState(header=rc.Header(stamp=rc.stamp_now()), name=names,
                                       position=positions, velocity=[0.0] * len(names)))


def play_until_exit(process, controller, seconds):
    """Runs the controller at 100 Hz until `process` exits or `seconds` pass."""
    deadline = time.monotonic() + seconds
    while process.poll() is None and time.monotonic() < deadline:
        controller.step()
        time.sleep(0.01)
    try:
        return process.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.communicate()


def vena_moves_cyclones_stages(vena, domain):
    dp = DomainParticipant(domain)
    controller = Controller(dp)
    for _ in range(20):  # joint states before vena joins
        controller.step()
        time.sleep(0.01)
    node = subprocess.Popen(
        [vena, "stages", "--to", "30,40,20,5,15", "--json", "--domain", str(domain),
         "--timeout-s", "20"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = play_until_exit(node, controller, 60)
        check(node.returncode == 0, f"vena stages ended well ({node.returncode}): {stderr[-500:]}")
        moves = [t for t in controller.trajectories if t.points]
        check(len(moves) == 1, f"one trajectory with points ({len(controller.trajectories)} in all)")
        if moves:
            t = moves[0]
            want = [0.03, 0.04, 0.02, math.radians(5), math.radians(15)]
            p = t.points[-1]
            check(t.joint_names == JOINTS, f"the trajectory names the stage joints: {t.joint_names}")
            check(len(p.positions) == 5 and all(abs(a - b) < 1e-12 for a, b in zip(p.positions, want)),
                  f"the trajectory's point is the pose in m and rad: {list(p.positions)}")
            seconds = p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
            # y: 40 mm at 20 mm/s and 200 mm/s^2 take 2.1 s, the slowest axis.
            check(abs(seconds - 2.1) < 0.01, f"the time to reach it is the slowest axis's ({seconds:.3f} s)")
        report = json.loads(stdout) if stdout.strip() else {}
        errors = report.get("error", {})
        check(bool(errors) and all(abs(errors[k]) <= a for k, a in ACCURACY.items()),
              f"vena settled within each axis's accuracy: {errors}")
        reached = report.get("reached", {})
        check(abs(reached.get("x_mm", 0) - 30) < 0.006 and abs(reached.get("pitch_deg", 0) - 15) < 0.06,
              f"where it settled: {reached}")
    finally:
        if node.poll() is None:
            node.kill()
            node.wait(timeout=10)


def a_missing_joint_is_refused(vena, domain):
    dp = DomainParticipant(domain)
    controller = Controller(dp, names=JOINTS[:4])
    node = subprocess.Popen(
        [vena, "stages", "--to", "30,40,20,5,15", "--domain", str(domain)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, stderr = play_until_exit(node, controller, 30)
        check(node.returncode == 2 and '"stage_pitch"' in stderr and "--stage-joints" in stderr,
              f"joint states without stage_pitch are refused, naming it ({node.returncode}): "
              f"{stderr.strip()[-300:]}")
        check(not [t for t in controller.trajectories if t.points], "and nothing moved")
    finally:
        if node.poll() is None:
            node.kill()
            node.wait(timeout=10)


def vena_shows_the_robot(vena, domain):
    node = subprocess.Popen(
        [vena, "ros2", "--no-record", "--domain", str(domain)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        dp = DomainParticipant(domain)
        controller = Controller(dp)
        controller.position = [0.03, 0.04, 0.02, math.radians(5), math.radians(15)]
        # The node is up for seconds before a viewer subscribes: the URDF must still come.
        start = time.monotonic()
        while time.monotonic() - start < 3.0:
            controller.step()
            time.sleep(0.01)
        latched = Qos(Policy.Reliability.Reliable(0), Policy.Durability.TransientLocal,
                      Policy.History.KeepLast(1))
        description = DataReader(dp, Topic(dp, "rt/robot_description", rc.String), qos=latched)
        tf = DataReader(dp, Topic(dp, "rt/tf", TFMessage),
                        qos=Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(100)))
        urdf, frames = None, None
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and node.poll() is None and (urdf is None or frames is None):
            controller.step()
            for m in rc.take_all(description):
                urdf = m.data
            for m in rc.take_all(tf):
                edges = {t.child_frame_id: t for t in m.transforms}
                x = edges.get("x_carriage")
                if x is not None and abs(x.transform.translation.x - 0.03) < 1e-9:
                    frames = edges
            time.sleep(0.01)
        check(urdf is not None and '<robot name="paper-robot">' in urdf,
              f"a late subscriber gets /robot_description, the URDF ({len(urdf or '')} chars)")
        want = {"x_carriage", "y_carriage", "z_carriage", "yaw_link", "end_effector",
                "feed_carriage", "ft_sensor", "needle_tip"}
        check(frames is not None and set(frames) == want,
              f"/tf holds the chain, with the stage joints' values: {sorted(frames or [])}")
        if frames:
            tip = frames["needle_tip"]
            check(tip.header.frame_id == "feed_carriage" and abs(tip.transform.translation.x - 0.05) < 1e-9,
                  f"the needle tip 50 mm along the feed carriage: {tip.header.frame_id}")
            y = frames["y_carriage"].transform.translation.y
            check(abs(y - 0.04) < 1e-9, f"stage_y at its joint state's 40 mm ({y} m)")
            pitch = frames["end_effector"].transform.rotation
            angle = 2 * math.atan2(pitch.y, pitch.w)
            check(abs(angle - math.radians(15)) < 1e-9,
                  f"stage_pitch turns the end effector 15 deg about +y ({math.degrees(angle):.3f})")
            age = time.time() - (tip.header.stamp.sec + tip.header.stamp.nanosec * 1e-9)
            check(0 <= age < 1.0, f"stamped with the system clock (age {age:.3f} s)")
    finally:
        node.kill()
        _, stderr = node.communicate(timeout=10)
        if stderr.strip():
            print(stderr.strip()[-500:], flush=True)


def main():
    vena = sys.argv[1]
    vena_moves_cyclones_stages(vena, 171)
    a_missing_joint_is_refused(vena, 172)
    vena_shows_the_robot(vena, 173)
    print(f"cyclone stages: {len(rc.PASSED)} passed, {len(rc.FAILURES)} failed", flush=True)
    sys.exit(1 if rc.FAILURES else 0)


if __name__ == "__main__":
    main()
