"""Interoperability of vena's DDS (RustDDS) with an independent one: Eclipse Cyclone DDS's Python
binding (PyPI `cyclonedds`), which declares the ROS 2 types by their DDS wire names as a ROS 2
node's rmw layer does. Loopback only: CYCLONEDDS_URI puts Cyclone on `lo`, without multicast,
discovering 127.0.0.1 by unicast; vena's DDS is loopback-only by default.

1. Cyclone reads `vena rig-sim --ros2`'s wrench and joint state with the plant's values, and drives
   its feed joint with velocity commands.
2. Cyclone plays the robot: a force curve with a drop over the feed position its joint state
   reports, the position driven by vena's velocity commands; `vena ros2 --once --json` stops the
   feed within one sample of the drop.
3. ROS time. Cyclone plays the robot on simulated time (`/clock`, rosgraph_msgs/msg/Clock, from
   1000 s, at half real time; the stamps on it): `vena ros2 --use-sim-time` stops within one
   sample of the drop, and measures the stream's rate on that time;
   without the flag it refuses, saying how many messages it rejected, why, how far the stamps
   are from its clock, and the flag. The same for a robot whose stamps count from its own start
   (`--relative-stamps`).

Usage: python3 ros2_cyclone.py PATH/TO/vena. Every loop is bounded in count and time; the vena
processes are killed at the end, also on a failure. Exit 0 when every check passed.
"""

import gc
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

CONFIG = """<CycloneDDS><Domain id="any"><General>
<Interfaces><NetworkInterface name="lo"/></Interfaces>
<AllowMulticast>false</AllowMulticast></General>
<Discovery><Peers><Peer Address="127.0.0.1"/></Peers>
<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
</Discovery></Domain></CycloneDDS>"""
# Set before cyclonedds is imported: every participant of this process reads it.
os.environ["CYCLONEDDS_URI"] = CONFIG

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int32, sequence, uint8, uint32  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: uint32 = 0
    stride: uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: uint32 = 0


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: sequence[float64] = field(default_factory=list)


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
class Empty(IdlStruct, typename="std_msgs::msg::dds_::Empty_"):
    structure_needs_at_least_one_member: uint8 = 0


SENSOR = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5))
RELIABLE = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(10))

FAILURES = []
PASSED = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    (PASSED if ok else FAILURES).append(what)


def stamp_of(t):
    return Time(sec=int(t), nanosec=int((t - int(t)) * 1e9))


def stamp_now():
    return stamp_of(time.time())


def take_all(reader):
    """The samples waiting on `reader`, data only: a writer that leaves (vena's node ending its
    trial) is delivered as an InvalidSample, which carries only the instance's new state."""
    return [s for s in reader.take(N=256) if type(s).__name__ != "InvalidSample"]


def rig_sim_to_cyclone(vena, domain):
    """Cyclone reads rig-sim's wrench and joint state and drives the joint."""
    rig = subprocess.Popen([vena, "rig-sim", "--ros2", "--domain", str(domain), "--rate", "100"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        dp = DomainParticipant(domain)
        wrench = DataReader(dp, Topic(dp, "rt/ft_sensor/wrench", WrenchStamped), qos=SENSOR)
        joint = DataReader(dp, Topic(dp, "rt/feed/joint_states", JointState), qos=SENSOR)
        command = DataWriter(dp, Topic(dp, "rt/feed_controller/commands", Float64MultiArray),
                             qos=RELIABLE)
        wrenches, joints = [], []
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and (len(wrenches) < 20 or len(joints) < 20):
            wrenches += take_all(wrench)
            joints += take_all(joint)
            time.sleep(0.01)
        check(len(wrenches) >= 20 and len(joints) >= 20,
              f"Cyclone reads rig-sim's wrench and joint state ({len(wrenches)}, {len(joints)})")
        if not joints:
            return
        j = joints[-1]
        check(j.name == ["feed"] and j.position == [0.0] and j.velocity == [0.0],
              f"the feed joint at rest at home: {j.name} {j.position} {j.velocity}")
        age = time.time() - (wrenches[-1].header.stamp.sec + wrenches[-1].header.stamp.nanosec * 1e-9)
        check(0 <= age < 1.0, f"the wrench is stamped with the system clock (age {age:.3f} s)")
        check(all(abs(w.wrench.force.z) < 0.05 for w in wrenches),
              "the needle in the air: no axial force")
        # Drive the joint at 2 mm/s for 2 s: the plant's axis follows (its command latency and
        # acceleration take a little), then stops on velocity 0, and the tip meets the skin
        # (rabbit-ear: 1.38 mm of travel) and feels it.
        speed = 0.002
        t0 = time.monotonic()
        pressed = []
        while time.monotonic() - t0 < 2.0:
            command.write(Float64MultiArray(data=[speed]))
            pressed += [w.wrench.force.z for w in take_all(wrench)]
            joints += take_all(joint)
            time.sleep(0.01)
        moving = joints[-1]
        check(abs(moving.velocity[0] - speed) < 1e-4,
              f"the joint moves at the commanded velocity ({moving.velocity[0]} m/s)")
        check(abs(moving.position[0] - speed * 2.0) < 0.0008,
              f"the joint's position is the commanded velocity times 2 s ({moving.position[0]} m)")
        check(max(pressed) > 0.05, f"the tip in the skin: axial force up to {max(pressed):.3f} N")
        for _ in range(20):
            command.write(Float64MultiArray(data=[0.0]))
            time.sleep(0.01)
        time.sleep(0.3)
        take_all(joint)
        time.sleep(0.05)
        rest = take_all(joint)
        check(bool(rest) and rest[-1].velocity == [0.0], "velocity 0 stops the joint")
        if rest:
            p1 = rest[-1].position[0]
            time.sleep(0.2)
            later = take_all(joint)
            check(bool(later) and later[-1].position[0] == p1, "at rest it stays")
    finally:
        rig.kill()
        rig.wait(timeout=10)


def cyclone_plays_the_robot(vena, domain, clock="wall", flags=(), refused_for=None, extra=None):
    """Cyclone is the robot; vena ros2 stops within one sample of the drop.

    clock: the robot's stamps, "wall" (the system clock), "sim" (simulated time from 1000 s,
    published on /clock) or "relative" (from the robot's start). With refused_for (a flag), vena
    must refuse the stamps and name that flag. extra(dp), if given, returns what the robot also
    does each turn of its loop, called as f(now, position, past the drop) (another topic it
    publishes). Returns vena's report and the events it published (wall clock only).
    """
    what = f"{clock} stamps, vena ros2 {' '.join(flags) or '(no flag)'}"
    # The paper's 20 Hz: a 150 ms watchdog, wide enough for a Python loop on a loaded 2-core
    # host (the collector off while it runs); at 2 mm/s the insertion has samples enough for the
    # detector.
    rate = 20.0
    period = 1.0 / rate
    skin, puncture = 1.38e-3, 3.0e-3  # axis positions, m (rabbit-ear's geometry on the rig)
    dp = DomainParticipant(domain)
    wrench = DataWriter(dp, Topic(dp, "rt/ft_sensor/wrench", WrenchStamped), qos=SENSOR)
    joint = DataWriter(dp, Topic(dp, "rt/feed/joint_states", JointState), qos=SENSOR)
    command = DataReader(dp, Topic(dp, "rt/feed_controller/commands", Float64MultiArray),
                         qos=RELIABLE)
    events = DataReader(dp, Topic(dp, "rt/vena/events", String), qos=RELIABLE)
    sim_clock = DataWriter(dp, Topic(dp, "rt/clock", Clock),
                           qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1)))
    each_turn = extra(dp) if extra is not None else None
    started = time.monotonic()
    # The simulator runs at half real time: the node's watchdogs and rate are on its time.
    real_time_factor = 0.5 if clock == "sim" else 1.0

    def robot_time():
        if clock == "sim":
            return 1000.0 + real_time_factor * (time.monotonic() - started)
        if clock == "relative":
            return time.monotonic() - started
        return time.time()

    out = tempfile.mkdtemp()
    node = subprocess.Popen(
        [vena, "ros2", "--once", "--json", "--no-record", "--domain", str(domain),
         "--rate", str(int(rate)), "--advance-mm", "0", "--speed", "2",
         "--out", os.path.join(out, "run"), *flags],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        rng = random.Random(7)
        position, velocity = 0.0, 0.0
        dropped_at = None  # index of the first sample after the drop
        stop_seen_after = None  # samples published after the drop when the stop came
        n = 0
        next_t = time.monotonic()
        deadline = next_t + 40
        seen_events = []
        last_clock = 0.0
        gc.disable()
        while node.poll() is None and time.monotonic() < deadline:
            now = time.monotonic()
            if each_turn is not None:
                each_turn(now, position, dropped_at is not None)
            if clock == "sim" and now - last_clock >= 0.005:
                # /clock at 200 Hz, as a simulator publishes it at every step.
                sim_clock.write(Clock(clock=stamp_of(robot_time())))
                last_clock = now
            if now < next_t:
                time.sleep(min(next_t - now, 0.001))
                continue
            next_t += period / real_time_factor
            for c in take_all(command):
                if c.data:
                    velocity = c.data[0]
                    if dropped_at is not None and stop_seen_after is None and velocity == 0.0:
                        stop_seen_after = n - dropped_at
            seen_events += [json.loads(e.data) for e in take_all(events)]
            position += velocity * period
            if dropped_at is None and position >= puncture:
                dropped_at = n
            if position < skin:
                force = 0.0
            elif dropped_at is None:
                force = 0.12e3 * (position - skin)
            else:
                force = 0.4 * 0.12e3 * (puncture - skin)
            force += rng.gauss(0.0, 0.002)
            stamp = stamp_of(robot_time())
            wrench.write(WrenchStamped(header=Header(stamp=stamp, frame_id="ft_sensor"),
                                       wrench=Wrench(force=Vector3(z=force))))
            joint.write(JointState(header=Header(stamp=stamp), name=["feed"],
                                   position=[position], velocity=[velocity]))
            n += 1
        gc.enable()
        try:
            stdout, stderr = node.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            node.kill()
            stdout, stderr = node.communicate()
        if refused_for is not None:
            # Every message rejected as stale: the count, the offset, and the flag that fixes it.
            print(stderr.strip(), flush=True)
            check(node.returncode == 1 and "were rejected" in stderr and " stale" in stderr
                  and "s behind the node's clock" in stderr and refused_for in stderr,
                  f"{what}: refused with the count, the offset and {refused_for} "
                  f"({node.returncode})")
            return
        check(node.returncode == 0,
              f"{what}: vena ros2 ended well ({node.returncode}): {stderr[-500:]}")
        report = json.loads(stdout) if stdout.strip() else {}
        keys = ("watchdog_s", "records_received", "records_garbage", "stream_rate_hz", "stop_t_s")
        print({k: report.get(k) for k in keys}, flush=True)
        trace = os.path.join(out, "run", "trace.csv")
        if report.get("stop_reason") != "vessel_entered" and os.path.exists(trace):
            with open(trace) as f:
                print(f.read(), flush=True)  # what the controller saw, for the failure
        check(report.get("stop_reason") == "vessel_entered",
              f"{what}: vena saw the drop: {report.get('stop_reason')} ({report.get('outcome')})")
        check(dropped_at is not None and stop_seen_after is not None and stop_seen_after <= 1,
              f"{what}: the stop came within one sample of the drop (after {stop_seen_after})")
        check(report.get("records_garbage") == 0,
              f"{what}: no message rejected ({report.get('records_garbage')})")
        if clock == "sim":
            rate_seen = report.get("stream_rate_hz") or 0.0
            # Far from the wall clock's 10 Hz; a loaded host's late Python publisher reads lower.
            check(0.7 * rate < rate_seen < 1.2 * rate,
                  f"{what}: the stream's rate on simulated time, at half real time "
                  f"({rate_seen:.1f} Hz, {rate:.0f} Hz simulated, {rate / 2:.0f} Hz real)")
        if clock != "wall":
            return
        kinds = [e.get("kind") for e in seen_events]
        check("detection" in kinds and "stop" in kinds,
              f"the node published its events on /vena/events: {sorted(set(kinds))}")
        return report, seen_events
    finally:
        if node.poll() is None:
            node.kill()
            node.wait(timeout=10)


def main():
    vena = sys.argv[1]
    if "--robot-only" not in sys.argv:
        rig_sim_to_cyclone(vena, 51)
    cyclone_plays_the_robot(vena, 52)
    cyclone_plays_the_robot(vena, 53, clock="sim", flags=("--use-sim-time",))
    cyclone_plays_the_robot(vena, 54, clock="sim", refused_for="--use-sim-time")
    cyclone_plays_the_robot(vena, 55, clock="relative", flags=("--relative-stamps",))
    cyclone_plays_the_robot(vena, 56, clock="relative", refused_for="--relative-stamps")
    print(f"cyclone: {len(PASSED)} passed, {len(FAILURES)} failed", flush=True)
    sys.exit(1 if FAILURES else 0)


if __name__ == "__main__":
    main()
