"""A Cyclone DDS peer for delayref-ros2's preflight (tests/node_tests/preflight.rs).
For each of three message types it reads /delayref/preflight/<kind>/out as
a ROS 2 node on rmw_cyclonedds would (DDS topic rt/..., type
<pkg>::msg::dds_::<Name>_, @final, XCDR1) and writes each message back on
/delayref/preflight/<kind>/in, changed so that the other side can tell it
was decoded and encoded here:
* sensor_msgs/msg/JointState: frame_id prefixed with "echo:", the stamp's
  nanoseconds plus one, every position doubled;
* geometry_msgs/msg/WrenchStamped (what a force/torque sensor broadcaster
  publishes): the force negated, frame_id prefixed;
* std_msgs/msg/Float64MultiArray (what a forward command controller
  takes): the data reversed, one dimension appended to the layout.
It stops by itself once it has echoed each type `--echoes` times, or after
`--seconds` s. Run with CYCLONEDDS_URI pointing at
ros2/cyclonedds-loopback.xml."""

import argparse
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from ros2_types import Float64MultiArray_, JointState_, MultiArrayDimension_, Vector3_, WrenchStamped_


def joint_state(m):
    m.header.frame_id = "echo:" + m.header.frame_id
    m.header.stamp.nanosec += 1
    m.position = [2.0 * x for x in m.position]
    return m


def wrench(m):
    m.header.frame_id = "echo:" + m.header.frame_id
    f = m.wrench.force
    m.wrench.force = Vector3_(-f.x, -f.y, -f.z)
    return m


def command(m):
    m.data = list(reversed(m.data))
    m.layout.dim = list(m.layout.dim) + [MultiArrayDimension_("joints", len(m.data), 1)]
    return m


KINDS = {
    "joint_states": (JointState_, joint_state),
    "wrench": (WrenchStamped_, wrench),
    "command": (Float64MultiArray_, command),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--echoes", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=30.0)
    args = ap.parse_args(argv)
    # ROS 2's default profile: reliable, volatile, the last 10 kept.
    qos = Qos(Policy.Reliability.Reliable(max_blocking_time=100_000_000), Policy.History.KeepLast(10),
              Policy.Durability.Volatile)
    dp = DomainParticipant(0)
    pairs = {}
    for kind, (cls, change) in KINDS.items():
        reader = DataReader(dp, Topic(dp, f"rt/delayref/preflight/{kind}/out", cls), qos=qos)
        writer = DataWriter(dp, Topic(dp, f"rt/delayref/preflight/{kind}/in", cls), qos=qos)
        pairs[kind] = (cls, change, reader, writer)
    start = time.monotonic()
    echoed = {kind: 0 for kind in KINDS}
    while time.monotonic() - start < args.seconds and min(echoed.values()) < args.echoes:
        for kind, (cls, change, reader, writer) in pairs.items():
            for m in reader.take(N=10):
                if isinstance(m, cls):
                    writer.write(change(m))
                    echoed[kind] += 1
                    print(f"echoed {kind} after {time.monotonic() - start:.2f} s", flush=True)
        time.sleep(0.01)
    # Stay a moment so the last echoes' reliable delivery completes.
    time.sleep(0.5)
    print(f"peer done: {echoed}", flush=True)
    return 0 if min(echoed.values()) > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
