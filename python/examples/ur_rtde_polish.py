"""Polishing on a UR e-Series through servoJ, with ur_rtde: the DRC streams
joint targets (scenarios/polish_ur5e_servo.toml) and takes its force from the
robot's built-in F/T sensor (getActualTCPForce).

    python python/examples/ur_rtde_polish.py --simulate                 # delayref's simulated UR
    python python/examples/ur_rtde_polish.py --robot 192.168.1.10      # a real UR (pip install ur_rtde)

NOT RUN ON HARDWARE. It is written against ur_rtde's documented API
(RTDEControlInterface: initPeriod, servoJ, waitPeriod, zeroFtSensor,
servoStop, stopScript; RTDEReceiveInterface: getActualQ, getActualQd,
getActualTCPForce, isProtectiveStopped), python/tests/test_client_api.py
checks every one of those calls against the installed ur_rtde package
(1.6.5, from PyPI; nothing connects), and CI runs it with --simulate,
where SimulatedUR plays those calls over delayref.SimulatedRobot (the
scenario's position-controlled arm and wrist sensor). Before a real run,
check the assumptions marked ASSUMPTION below on your robot.
"""

import argparse
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() not in (HERE, HERE.parent)]

import numpy as np  # noqa: E402

import delayref  # noqa: E402

ROOT = HERE.parents[1]
SCENARIO = ROOT / "scenarios" / "polish_ur5e_servo.toml"
# The simulated robot's wrist sensor (the UR's built-in one is noisier than
# an ATI; its driver compensates the configured payload) and the DRC's
# processing of it: no tare and no tool model in the controller, because
# zeroFtSensor() and the robot's payload setting do both. The watchdog
# holds the path if the force signal stops or the force passes 25 N.
SENSOR = {
    "tool.shape": '{ type = "sphere", radius = 0.02 }',
    "tool.mass": "0.5",
    "tool.com": "[0.0, 0.0, 0.05]",
    "sensor.bias": "[0.4, -0.3, 2.0, 0.0, 0.0, 0.0]",
    "sensor.noise_force": "0.3",
    "sensor.bandwidth": "200.0",
    "sensor.latency": "0.002",
    "sensor.seed": "5",
    "drc.sensor.compensate_tool": "false",
    "drc.watchdog.stale_after": "0.02",
    "drc.watchdog.force_limit": "25.0",
}


class SimulatedUR:
    """ur_rtde's calls used here, played by delayref.SimulatedRobot.

    getActualTCPForce is modelled as UR documents it: the wrench at the TCP
    in the base frame, the payload's weight taken off by the robot, and
    zeroFtSensor() zeroing what it reads at that moment.
    """

    def __init__(self, scenario, period, protective_stop_at=None):
        self.robot = scenario.simulated_robot()
        robot = scenario.robot()
        self.model = delayref.Model.from_urdf(robot["urdf"], lock=robot["locked"] or None)
        self.tool = robot["tool"]
        self.payload = float(scenario.get("tool.mass"))
        self.period = period
        self.stop_at = protective_stop_at
        self.t = 0.0
        self.zero = np.zeros(6)
        self.state = self.robot.read(0.0)

    # RTDEControlInterface
    def initPeriod(self):
        return self.t

    def waitPeriod(self, t_start):
        self.t = t_start + self.period
        self.state = self.robot.read(self.t)

    def servoJ(self, q, speed, acceleration, time, lookahead_time, gain):
        self.robot.write(np.asarray(q))
        return True

    def zeroFtSensor(self):
        self.zero = self._tcp_wrench()
        return True

    def servoStop(self, a=10.0):
        return True

    def stopScript(self):
        pass

    # RTDEReceiveInterface
    def getActualQ(self):
        return list(self.state["q"])

    def getActualQd(self):
        return list(self.state["v"])

    def getActualTCPForce(self):
        return list(self._tcp_wrench() - self.zero)

    def isProtectiveStopped(self):
        return self.stop_at is not None and self.t >= self.stop_at

    def _tcp_wrench(self):
        w = self.state["wrench"]
        r = delayref.frame_placement(self.model, self.state["q"], self.tool)[:3, :3]
        weight = np.array([0.0, 0.0, -9.81]) * self.payload
        return np.concatenate([r @ w[:3] - weight, r @ w[3:]])


def connect(ip):
    """A real UR: ur_rtde's two interfaces (imported only here)."""
    import rtde_control
    import rtde_receive

    return rtde_control.RTDEControlInterface(ip), rtde_receive.RTDEReceiveInterface(ip)


def polish(control: "rtde_control.RTDEControlInterface", receive: "rtde_receive.RTDEReceiveInterface",
           controller, model, tool, seconds, servo):
    """The loop, the same for the real and the simulated robot. Returns the
    per-tick log and why it ended."""
    period = controller.control_period
    control.zeroFtSensor()
    log = {"t": [], "force": [], "delay": []}
    ended = "done"
    for k in range(int(round(seconds / period))):
        t_start = control.initPeriod()
        if receive.isProtectiveStopped():
            # A protective stop: the robot has stopped itself. Stop streaming
            # and end the program; an operator clears the stop.
            ended = f"protective stop at t = {k * period:.3f} s"
            break
        q = np.array(receive.getActualQ())
        qd = np.array(receive.getActualQd())
        # ASSUMPTION: getActualTCPForce is the environment's wrench on the
        # tool, base frame, payload compensated and zeroed. The controller
        # takes the sensor frame (the tool frame here), hence Rᵀ.
        f = np.array(receive.getActualTCPForce())
        r = delayref.frame_placement(model, q, tool)[:3, :3]
        wrench = np.concatenate([r.T @ f[:3], r.T @ f[3:]])
        target = controller.step(k * period, q, qd, wrench=wrench)
        control.servoJ(list(target), 0.0, 0.0, period, servo["lookahead_time"], servo["gain"])
        control.waitPeriod(t_start)
        log["t"].append(k * period)
        log["force"].append(float(f[2]))
        log["delay"].append(controller.delay)
    control.servoStop()
    control.stopScript()
    return {key: np.array(v) for key, v in log.items()}, ended


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    where = ap.add_mutually_exclusive_group(required=True)
    where.add_argument("--simulate", action="store_true", help="delayref's simulated UR instead of a robot")
    where.add_argument("--robot", metavar="IP", help="the robot's address")
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--protective-stop-at", type=float, default=None,
                    help="with --simulate: the robot stops itself at this time, s")
    args = ap.parse_args(argv)
    scenario = delayref.Scenario.load(SCENARIO)
    for path, value in SENSOR.items():
        scenario.set(path, value)
    controller = scenario.controller()
    assert controller.command_kind == "joint_position"
    robot = scenario.robot()
    model = delayref.Model.from_urdf(robot["urdf"], lock=robot["locked"] or None)
    servo = {k: float(scenario.get(f"plant.servo.{k}")) for k in ("lookahead_time", "gain")}
    if args.simulate:
        sim = SimulatedUR(scenario, controller.control_period, args.protective_stop_at)
        control = receive = sim
    else:
        control, receive = connect(args.robot)
    log, ended = polish(control, receive, controller, model, robot["tool"], args.seconds, servo)
    safety = controller.safety()
    late = log["force"][log["t"] > 0.75 * args.seconds] if len(log["t"]) else np.array([])
    print(f"{ended}; {len(log['t'])} cycles at {1 / controller.control_period:.0f} Hz")
    if late.size:
        print(f"TCP force along z over the last quarter: mean {late.mean():.2f} N, "
              f"range {late.min():.2f} to {late.max():.2f} N (1/α = 10 N)")
    print(f"watchdog: {safety['hold']['reason'] if safety['hold'] else 'no hold'}")
    return {"log": log, "ended": ended, "safety": safety, "robot": control}


if __name__ == "__main__":
    main()
