"""The second channel over ROS 2 from an independent DDS (issue 27): Eclipse Cyclone DDS's
Python binding plays the robot as in ros2_cyclone.py and also publishes the confirmation
channel that `vena ros2 --confirmation` subscribes to, and vena uses it: the verdicts are in the
events vena publishes on /vena/events and they decide the outcome (no ground truth over ROS 2).
Loopback only, as ros2_cyclone.py (its CYCLONEDDS_URI: `lo`, no multicast, unicast discovery to
127.0.0.1).

1. /vena/tip_impedance_ohm (std_msgs/msg/Float64, ohm): +inf above the skin, a tissue's
   2500 ohm in it, a blood's 1400 ohm from the drop on. vena stops on the drop (--advance-mm 0),
   reads blood at rest: `success`, with `confirmation` events tissue then blood.
2. The same, blood only 0.5 mm past the drop (the tip rests in the wall): `false_stop`.
3. That again with `--confirm gate`: the stop is rejected (a `rejection` event), the insertion
   resumes to the first reading of blood and stops there: `success`.
4. /vena/blood_confirmed (std_msgs/msg/Bool), a flashback detector: false, then true from the
   drop on: `success`.

Usage: python3 ros2_cyclone_confirmation.py PATH/TO/vena. Every loop is bounded (those of
ros2_cyclone.py); exit 0 when every check passed.
"""

import os
import sys
from dataclasses import dataclass

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ros2_cyclone as robot  # noqa: E402  (sets CYCLONEDDS_URI before cyclonedds loads)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

SKIN, PUNCTURE = 1.38e-3, 3.0e-3  # the robot's skin and drop, axis positions in m (ros2_cyclone.py's)
PERIOD = 0.01  # the channel publishes at 100 Hz: ten messages per 0.1 s watchdog


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64 = 0.0


@dataclass
class Bool(IdlStruct, typename="std_msgs::msg::dds_::Bool_"):
    data: bool = False


# Best effort, keep last 5: the channel's QoS (vena_ros2::confirmation).
CHANNEL = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5))


def impedance(blood_past_drop_m):
    """The tip's impedance on /vena/tip_impedance_ohm: blood `blood_past_drop_m` past the drop."""

    def start(dp):
        writer = DataWriter(dp, Topic(dp, "rt/vena/tip_impedance_ohm", Float64), qos=CHANNEL)
        last = [0.0]

        def turn(now, position, _dropped):
            if now - last[0] < PERIOD:
                return
            last[0] = now
            if position < SKIN:
                ohm = float("inf")
            elif position >= PUNCTURE + blood_past_drop_m:
                ohm = 1400.0
            else:
                ohm = 2500.0
            writer.write(Float64(data=ohm))

        return turn

    return start


def flashback(dp):
    """A flashback detector on /vena/blood_confirmed: true from the drop on."""
    writer = DataWriter(dp, Topic(dp, "rt/vena/blood_confirmed", Bool), qos=CHANNEL)
    last = [0.0]

    def turn(now, _position, dropped):
        if now - last[0] >= PERIOD:
            last[0] = now
            writer.write(Bool(data=dropped))

    return turn


def played(vena, domain, extra, flags):
    result = robot.cyclone_plays_the_robot(vena, domain, flags=flags, extra=extra)
    return result if result is not None else ({}, [])


def main():
    vena = sys.argv[1]
    # 1. Both channels agree.
    report, events = played(vena, 61, impedance(0.0), ("--confirmation", "impedance"))
    verdicts = [e.get("verdict") for e in events if e.get("kind") == "confirmation"]
    robot.check(report.get("outcome") == "success" and report.get("outcome_from") == "controller",
                f"impedance: blood at rest, a success ({report.get('outcome')})")
    # Over range in the air, tissue, blood at rest (then back out through the tissue).
    robot.check(verdicts[:3] == ["unknown", "tissue", "blood"],
                f"impedance: vena published its verdicts on /vena/events: {verdicts}")
    # 2. The tip at rest in the wall.
    report, _ = played(vena, 62, impedance(0.5e-3), ("--confirmation", "impedance"))
    robot.check(report.get("outcome") == "false_stop",
                f"impedance: tissue at rest, a false stop ({report.get('outcome')})")
    # 3. Gated: rejected, resumed to blood.
    report, events = played(vena, 63, impedance(0.5e-3),
                            ("--confirmation", "impedance", "--confirm", "gate"))
    kinds = [e.get("kind") for e in events]
    robot.check(report.get("outcome") == "success" and "rejection" in kinds,
                f"gate: the stop in the wall rejected, resumed to blood ({report.get('outcome')}, "
                f"{kinds.count('rejection')} rejection)")
    # 4. A flashback detector.
    report, events = played(vena, 64, flashback, ("--confirmation", "flashback"))
    verdicts = [e.get("verdict") for e in events if e.get("kind") == "confirmation"]
    robot.check(report.get("outcome") == "success" and verdicts[:2] == ["unknown", "blood"],
                f"flashback: blood at rest, a success ({report.get('outcome')}, {verdicts})")
    print(f"cyclone confirmation: {len(robot.PASSED)} passed, {len(robot.FAILURES)} failed",
          flush=True)
    sys.exit(1 if robot.FAILURES else 0)


if __name__ == "__main__":
    main()
