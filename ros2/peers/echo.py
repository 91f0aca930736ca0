"""A Cyclone DDS peer for delayref-ros2's preflight (tests/preflight.rs):
it reads sensor_msgs/msg/JointState on /delayref/preflight/out as a ROS 2
node on rmw_cyclonedds would (DDS topic rt/..., type
sensor_msgs::msg::dds_::JointState_, @final, XCDR1) and writes each back
on /delayref/preflight/in, changed so that the other side can tell it was
decoded and encoded here: frame_id prefixed with "echo:", the stamp's
nanoseconds plus one, every position doubled. It stops by itself after
`--echoes` messages or `--seconds` s. Run with CYCLONEDDS_URI pointing at
ros2/cyclonedds-loopback.xml."""

import argparse
import sys
import time
from dataclasses import dataclass

import cyclonedds.idl.annotations as annotate
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct, types
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic


@dataclass
@annotate.final
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32
    nanosec: types.uint32


@dataclass
@annotate.final
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str


@dataclass
@annotate.final
class JointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_
    name: types.sequence[str]
    position: types.sequence[types.float64]
    velocity: types.sequence[types.float64]
    effort: types.sequence[types.float64]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--echoes", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=30.0)
    args = ap.parse_args(argv)
    # ROS 2's default profile: reliable, volatile, the last 10 kept.
    qos = Qos(Policy.Reliability.Reliable(max_blocking_time=100_000_000), Policy.History.KeepLast(10),
              Policy.Durability.Volatile)
    dp = DomainParticipant(0)
    reader = DataReader(dp, Topic(dp, "rt/delayref/preflight/out", JointState_), qos=qos)
    writer = DataWriter(dp, Topic(dp, "rt/delayref/preflight/in", JointState_), qos=qos)
    start, echoed = time.monotonic(), 0
    while time.monotonic() - start < args.seconds and echoed < args.echoes:
        for m in reader.take(N=10):
            if not isinstance(m, JointState_):
                continue
            m.header.frame_id = "echo:" + m.header.frame_id
            m.header.stamp.nanosec += 1
            m.position = [2.0 * x for x in m.position]
            writer.write(m)
            echoed += 1
            print(f"echoed {m.header.frame_id} after {time.monotonic() - start:.2f} s", flush=True)
        time.sleep(0.01)
    # Stay a moment so the last echo's reliable delivery completes.
    time.sleep(0.5)
    print(f"peer done: {echoed} echoed", flush=True)
    return 0 if echoed else 1


if __name__ == "__main__":
    sys.exit(main())
