"""A Cyclone DDS peer that plays delayref's SimulatedRobot for the ROS 2
node (tests/node_tests/wire.rs), as a ros2_control robot would look on the wire: it
publishes sensor_msgs/msg/JointState on rt/joint_states and the wrist
sensor's geometry_msgs/msg/WrenchStamped on
rt/force_torque_sensor_broadcaster/wrench at 500 Hz (sensor-data QoS),
takes std_msgs/msg/Float64MultiArray torques from
rt/forward_effort_controller/commands and reads delayref_msgs/msg/DrcState
on rt/delayref/state, with ROS 2 type names and @final types (XCDR1).

Lockstep: the simulated time advances 2 ms per step, paced by the wall
clock, and each step waits for the node's answer to the joint state it
published (the DrcState stamped with that joint state's stamp; the node
sends the command just before it) before it applies the latest command.
The latency of each answer is measured on the wall clock.

Before the polish it plays the faults, each followed by 'resume': a joint
state with a wrong joint name, one with a NaN, a truncated message, a
malformed one (a string length past the end), and silence longer than
stale_after. It writes a JSON report and stops by itself. Run with
CYCLONEDDS_URI pointing at ros2/cyclonedds-loopback.xml."""

import argparse
import json
import math
import os
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import delayref
from ros2_types import (DrcState_, Float64MultiArray_, Header_, JointState_, MalformedJointState_,
                        String_, Time_, Trigger_Request_, Trigger_Response_, TruncatedJointState_, Vector3_,
                        Wrench_, WrenchStamped_)


STEP = 0.002  # s: 500 Hz


def stamp_of(ns):
    return Time_(ns // 1_000_000_000, ns % 1_000_000_000)


class Peer:
    def __init__(self, scenario, contact, answer_timeout):
        self.scenario = delayref.Scenario.load(scenario)
        self.robot = self.scenario.simulated_robot()
        self.joints = self.robot.joint_names
        self.contact = contact
        self.answer_timeout = answer_timeout
        # ROS 2's sensor-data profile for the robot's outputs, its default
        # profile for the commands and the state.
        sensor = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5), Policy.Durability.Volatile)
        reliable = Qos(Policy.Reliability.Reliable(max_blocking_time=100_000_000), Policy.History.KeepLast(10),
                       Policy.Durability.Volatile)
        dp = DomainParticipant(0)
        self.js = DataWriter(dp, Topic(dp, "rt/joint_states", JointState_), qos=sensor)
        self.wr = DataWriter(dp, Topic(dp, "rt/force_torque_sensor_broadcaster/wrench", WrenchStamped_), qos=sensor)
        self.cmd = DataWriter(dp, Topic(dp, "rt/delayref/command", String_), qos=reliable)
        self.commands = DataReader(dp, Topic(dp, "rt/forward_effort_controller/commands", Float64MultiArray_),
                                   qos=reliable)
        self.states = DataReader(dp, Topic(dp, "rt/delayref/state", DrcState_), qos=reliable)
        # The bad writers, on their own participants: their types share
        # JointState_'s name.
        bad = []
        for cls in (TruncatedJointState_, MalformedJointState_):
            p = DomainParticipant(0)
            bad.append(DataWriter(p, Topic(p, "rt/joint_states", cls), qos=sensor))
        self.truncated, self.malformed = bad
        # The Trigger services' clients, as rmw_cyclonedds makes them.
        self.services = {}
        for word in ("start", "hold", "resume"):
            rq = DataWriter(dp, Topic(dp, f"rq/delayref/{word}Request", Trigger_Request_), qos=reliable)
            rr = DataReader(dp, Topic(dp, f"rr/delayref/{word}Reply", Trigger_Response_), qos=reliable)
            self.services[word] = (rq, rr)
        self.client = list(os.urandom(8))
        self.sequence = 0
        self.command = None
        self.t = 0.0
        self.st = self.robot.read(0.0)
        self.last_state = None
        self.report = {"latency": [], "unanswered": 0, "steps": 0, "states": [], "faults": [],
                       "forces": []}

    def poll(self):
        for m in self.commands.take(N=20):
            if isinstance(m, Float64MultiArray_):
                self.command = list(m.data)
        got = []
        for m in self.states.take(N=20):
            if isinstance(m, DrcState_):
                self.last_state = m
                got.append(m)
        return got

    def publish(self, names=None, position=None):
        """The robot's state now, stamped now; returns the stamp (ns)."""
        ns = time.time_ns()
        st = self.st
        self.js.write(JointState_(Header_(stamp_of(ns), "world"), names or self.joints,
                                  position or list(st["q"]), list(st["v"]), []))
        if st["wrench"] is not None:
            age = self.t - st["wrench_time"]
            w = [float(x) for x in st["wrench"]]
            self.wr.write(WrenchStamped_(Header_(stamp_of(ns - int(age * 1e9)), "tool0"),
                                         Wrench_(Vector3_(*w[:3]), Vector3_(*w[3:]))))
        return ns

    def step(self, names=None, position=None, record=True):
        """One lockstep step: publish, wait for the answer, apply the
        latest command, advance 2 ms."""
        sent = self.publish(names, position)
        want = stamp_of(sent)
        answered = None
        deadline = time.monotonic() + self.answer_timeout
        while answered is None and time.monotonic() < deadline:
            for m in self.poll():
                if m.header.stamp == want:
                    answered = m
                    break
            else:
                time.sleep(0.00005)
        if answered is None:
            self.report["unanswered"] += 1
        else:
            self.report["latency"].append((time.time_ns() - sent) * 1e-9)
        if self.command is not None:
            self.robot.write(self.command)
        self.t += STEP
        self.st = self.robot.read(self.t)
        self.report["steps"] += 1
        if record:
            s = self.last_state
            self.report["forces"].append([self.t, self.st["forces"].get(self.contact, 0.0)])
            if s is not None:
                p = s.reference_pose.position
                self.report["states"].append([self.t, s.path_variable, s.held, [p.x, p.y, p.z],
                                              list(s.normal_force)])
        return answered

    def wait_state(self, pred, seconds, keep_stepping=True):
        """Steps (or, with keep_stepping False, only listens) until a state
        satisfies pred; returns it and the wall time, or (None, None)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if keep_stepping:
                self.pace()
                self.step()
                msgs = [self.last_state] if self.last_state is not None else []
            else:
                msgs = self.poll()
                time.sleep(0.0002)
            for m in msgs:
                if m is not None and pred(m):
                    return m, time.monotonic()
        return None, None

    def pace(self):
        """Sleeps until the wall clock reaches the simulated time."""
        wait = self.wall0 + self.t - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        elif wait < -0.05:
            # Far behind (a hold of the peer's own): start pacing again.
            self.wall0 = time.monotonic() - self.t

    def send(self, text):
        self.cmd.write(String_(text))

    def trigger(self, word, seconds=2.0):
        """Calls the node's Trigger service `word`, stepping meanwhile;
        returns its (success, message), or None without an answer."""
        rq, rr = self.services[word]
        self.sequence += 1
        rq.write(Trigger_Request_(self.client, 0, self.sequence, 0))
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for m in rr.take(N=10):
                if isinstance(m, Trigger_Response_) and m.sequence_low == self.sequence:
                    return [m.success, m.message]
            self.pace()
            self.step()
        return None

    def resume(self, fault, service=False):
        if service:
            fault["service"] = self.trigger("resume")
        else:
            self.send("resume")
        m, _ = self.wait_state(lambda m: not m.held, 2.0)
        fault["resumed"] = m is not None
        fault["l_after"] = m.path_variable if m is not None else None

    def fault(self, kind, act, service=False):
        """Plays one fault, then resumes."""
        before = self.last_state
        f = {"kind": kind, "l_before": before.path_variable if before else None}
        t0 = time.monotonic()
        act()
        m, t1 = self.wait_state(lambda m: m.held, 1.0)
        f["held"] = m is not None
        f["reason"] = m.hold_reason if m else None
        f["after"] = (t1 - t0) if m else None
        # Held: the path stays where it was.
        l_held = []
        for _ in range(20):
            self.pace()
            self.step()
            l_held.append(self.last_state.path_variable)
        f["l_held"] = l_held
        self.resume(f, service)
        self.report["faults"].append(f)

    def silence(self, seconds):
        """Publishes nothing for `seconds`; returns when the node said it held."""
        before = self.last_state
        f = {"kind": "silence", "l_before": before.path_variable if before else None}
        t0 = time.monotonic()
        m, t1 = self.wait_state(lambda m: m.held, seconds, keep_stepping=False)
        f["held"] = m is not None
        f["reason"] = m.hold_reason if m else None
        f["after"] = (t1 - t0) if m else None
        f["l_held"] = [m.path_variable] if m else []
        rest = t0 + seconds - time.monotonic()
        if rest > 0:
            time.sleep(rest)
        self.wall0 = time.monotonic() - self.t
        # Fresh joint states first: resumed on a stale one, the node holds again.
        for _ in range(5):
            self.pace()
            self.step()
        self.resume(f)
        self.report["faults"].append(f)

    def run(self, polish_seconds, discovery_seconds):
        self.wall0 = time.monotonic()
        # Discovery: until the node answers a joint state (it is held, not
        # started, and sends its gravity torque).
        m, _ = self.wait_state(lambda m: True, discovery_seconds)
        self.report["discovered"] = m is not None
        if m is None:
            return
        self.report["first_reason"] = m.hold_reason
        # Before the start, resume is refused; then start by the service
        # (the String command is the fallback when it does not answer).
        self.report["early_resume"] = self.trigger("resume")
        self.report["start_service"] = self.trigger("start")
        if self.report["start_service"] is None:
            self.send("start")
        m, _ = self.wait_state(lambda m: not m.held or "not started" not in m.hold_reason, 2.0)
        self.report["started"] = m is not None
        # Let the tare finish and the approach begin.
        self.wait_state(lambda m: not m.held, 2.0)
        for _ in range(100):
            self.pace()
            self.step()
        wrong = list(self.joints)
        wrong[2] = wrong[2] + "_x"
        self.fault("joint_name", lambda: (self.pace(), self.step(names=wrong)), service=True)
        nan = list(self.st["q"])
        nan[1] = math.nan
        self.fault("nan", lambda: (self.pace(), self.step(position=nan)))
        stamp = Header_(stamp_of(time.time_ns()), "world")
        self.fault("truncated", lambda: self.truncated.write(TruncatedJointState_(stamp)))
        self.fault("malformed", lambda: self.malformed.write(MalformedJointState_(stamp, [0xFFFFFF00])))
        self.silence(0.1)
        self.report["polish_from"] = self.t
        end = self.t + polish_seconds
        while self.t < end:
            self.pace()
            self.step()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--contact", default="table")
    ap.add_argument("--polish-seconds", type=float, default=8.0)
    ap.add_argument("--discovery-seconds", type=float, default=20.0)
    ap.add_argument("--answer-timeout", type=float, default=0.05)
    ap.add_argument("--report", required=True)
    args = ap.parse_args(argv)
    peer = Peer(args.scenario, args.contact, args.answer_timeout)
    peer.run(args.polish_seconds, args.discovery_seconds)
    peer.send("hold")
    m, _ = peer.wait_state(lambda m: m.held and "operator" in m.hold_reason, 1.0, keep_stepping=False)
    peer.report["final_hold"] = m.hold_reason if m else None
    with open(args.report, "w") as f:
        json.dump(peer.report, f)
    print(f"peer done: {peer.report['steps']} steps, {peer.report['unanswered']} unanswered", flush=True)
    return 0 if peer.report.get("discovered") else 1


if __name__ == "__main__":
    sys.exit(main())
