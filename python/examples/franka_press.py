"""A force-limited press on a Franka arm through pylibfranka's torque
control loop: the DRC (computed torque, 1 kHz, 1000 N·m/s torque-rate
limit) presses a 2 cm ball tool into a table at 1/α = 10 N, with no wrist
sensor. Its force is one of two estimates (``--force``):

* ``franka`` (the default): libfranka's own external-wrench estimate
  ``O_F_ext_hat_K``, which the robot compensates for its payload;
* ``observer``: delayref's momentum observer (``[drc.force_estimate]``) on
  the link-side joint torques ``tau_J``, tared at the start pose, for a
  controller that wants its own model, gain and tare.

    python python/examples/franka_press.py --simulate                    # delayref's simulated Panda
    python python/examples/franka_press.py --simulate --force observer
    python python/examples/franka_press.py --robot 172.16.0.2            # a real arm (pip install pylibfranka)

NOT RUN ON HARDWARE. It is written against pylibfranka's documented API
(Robot, start_torque_control, readOnce → (state, duration), writeOnce with
Torques and motion_finished; RobotState q, dq, O_F_ext_hat_K, tau_J),
python/tests/test_client_api.py checks every one of those against the
installed pylibfranka package (0.21.3, from PyPI; nothing connects), and CI runs
it with --simulate, where SimulatedFranka plays those calls over
delayref.SimulatedRobot. Before a real run, check the assumptions marked
ASSUMPTION below on your robot.
"""

import argparse
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() not in (HERE, HERE.parent)]

import numpy as np  # noqa: E402

import delayref  # noqa: E402

ROOT = HERE.parents[1]
# The flange of the bundled Panda at this pose is at (0.4635, 0, 0.5062) m,
# pointing down; the ball's bottom is 4 cm below it, the table 1 cm lower,
# and the path goes 4 cm down: 3 cm into the table.
CELL = """
description = "A Panda presses a 2 cm ball into a table at 10 N through Franka's torque interface."

[robot]
urdf = "../robots/panda_arm.urdf"
tool = "panda_flange"
initial_q = [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]

[tool]
shape = { type = "sphere", radius = 0.02 }
position = [0.0, 0.0, 0.02]
mass = 0.3

[[environment]]
name = "table"
shape = { type = "plane", normal = [0.0, 0.0, 1.0] }
position = [0.0, 0.0, 0.4562]
stiffness = 20000.0
damping = 100.0
friction = 0.3

[path]
type = "line"
start = "tool"
end = [0.4635, 0.0, 0.4662]
timing = { type = "min_jerk", duration = 3.0 }

[drc]
torque_rate_limit = 1000.0
[[drc.law]]
contact = "table"
type = "linear"
alpha = 0.1

# Franka's estimate is payload-compensated by the robot: no tare and no tool
# model in the controller; it is noisier than a wrist sensor.
[drc.sensor]
compensate_tool = false
lowpass = 30.0

[drc.watchdog]
stale_after = 0.01
force_limit = 30.0

[inner]
type = "joint_ct"

# The estimate as the simulated robot gives it.
[sensor]
noise_force = 0.5
bandwidth = 100.0
latency = 0.001
seed = 2

[sim]
duration = 6.0
"""


# `--force observer`: the same cell with the observer in place of the
# sensor chain; the simulated arm measures its link-side torques with
# Franka-like noise.
OBSERVER = """
[drc.force_estimate]
gain = 100.0
tare_samples = 100

[plant.torque_sensor]
kind = "link"
noise = 0.05
seed = 3
"""


def cell(force):
    """The press's scenario text with the chosen force source."""
    if force == "franka":
        return CELL
    head, rest = CELL.split("[drc.sensor]", 1)
    rest = rest.split("[drc.watchdog]", 1)[1]
    return head + OBSERVER + "\n[drc.watchdog]" + rest


class ControlException(RuntimeError):
    """The simulated arm's reflex (pylibfranka raises its own)."""


class _Torques:
    """pylibfranka.Torques' fields used here."""

    def __init__(self, tau):
        self.tau_J = list(tau)
        self.motion_finished = False


class _State:
    """pylibfranka.RobotState's fields used here."""

    def __init__(self, q, dq, wrench, tau_j):
        self.q, self.dq, self.O_F_ext_hat_K = list(q), list(dq), list(wrench)
        self.tau_J = list(tau_j)


class SimulatedFranka:
    """pylibfranka.Robot's calls used here, played by delayref.SimulatedRobot.

    As on the robot: commanded torques exclude gravity (the robot adds its
    own model's), and O_F_ext_hat_K is the external wrench in the base frame,
    payload compensated, with forces the robot applies to the environment
    positive.
    """

    Torques = _Torques

    def __init__(self, scenario, reflex_at=None):
        self.robot = scenario.simulated_robot()
        robot = scenario.robot()
        self.model = delayref.Model.from_urdf(robot["urdf"])
        self.tool = robot["tool"]
        self.payload = float(scenario.get("tool.mass"))
        self.reflex_at = reflex_at
        self.t = 0.0
        self.true_force = []  # the table's force, which only a simulation knows

    def start_torque_control(self):
        return self

    # ActiveControl
    def readOnce(self):
        s = self.robot.read(self.t)
        if self.reflex_at is not None and self.t >= self.reflex_at:
            raise ControlException("cartesian_reflex: the simulated arm stopped itself")
        r = delayref.frame_placement(self.model, s["q"], self.tool)[:3, :3]
        w = s["wrench"] if s["wrench"] is not None else np.zeros(6)
        env = np.concatenate([r @ w[:3] - np.array([0.0, 0.0, -9.81]) * self.payload, r @ w[3:]])
        self._q = s["q"]
        self.true_force.append(s["forces"]["table"])
        tau_j = s["tau_measured"] if s["tau_measured"] is not None else np.full(len(s["q"]), np.nan)
        return _State(s["q"], s["v"], -env, tau_j), 1e-3

    def writeOnce(self, torques):
        g = delayref.gravity_torques(self.model, self._q)
        self.robot.write(np.asarray(torques.tau_J) + g)
        self.t += 1e-3


def connect(ip):
    """A real arm: pylibfranka (imported only here)."""
    import pylibfranka

    return pylibfranka.Robot(ip), pylibfranka.Torques, pylibfranka.ControlException


def press(robot: "pylibfranka.Robot", torques_type: "type[pylibfranka.Torques]", errors, controller, model, tool,
          seconds, force="franka"):
    """The torque loop, the same for the real and the simulated arm."""
    n = int(round(seconds / 1e-3))
    log = {"t": [], "force": [], "tau_rate": []}
    ended = "done"
    control = robot.start_torque_control()
    last = None
    try:
        for k in range(n):
            state, _duration = control.readOnce()
            q, dq = np.array(state.q), np.array(state.dq)
            # ASSUMPTION: O_F_ext_hat_K counts forces the robot applies to the
            # environment as positive; the DRC needs the environment's push
            # on the tool, in the sensor (flange) frame.
            f = -np.array(state.O_F_ext_hat_K)
            if force == "observer":
                # ASSUMPTION: tau_J is the measured link-side torque, gravity
                # included (the torque the link sees), joint order.
                tau = controller.step(k * 1e-3, q, dq, tau_measured=np.array(state.tau_J))
            else:
                r = delayref.frame_placement(model, q, tool)[:3, :3]
                tau = controller.step(k * 1e-3, q, dq, wrench=np.concatenate([r.T @ f[:3], r.T @ f[3:]]))
            # Franka adds its own gravity model: command τ − g(q).
            command = torques_type(list(tau - delayref.gravity_torques(model, q)))
            command.motion_finished = k == n - 1
            control.writeOnce(command)
            log["t"].append(k * 1e-3)
            # The force the DRC's law saw: Franka's estimate, or the observer's.
            log["force"].append(float(f[2]) if force == "franka" else float(controller.signals()["law_force"]))
            log["tau_rate"].append(0.0 if last is None else float(np.max(np.abs(tau - last)) / 1e-3))
            last = tau
    except errors as e:
        ended = f"stopped by the robot: {e}"
    return {key: np.array(v) for key, v in log.items()}, ended


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    where = ap.add_mutually_exclusive_group(required=True)
    where.add_argument("--simulate", action="store_true", help="delayref's simulated Panda instead of a robot")
    where.add_argument("--robot", metavar="IP", help="the robot's address")
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--reflex-at", type=float, default=None, help="with --simulate: a reflex stops the arm at this time, s")
    ap.add_argument("--force", choices=["franka", "observer"], default="franka",
                    help="the force estimate: libfranka's O_F_ext_hat_K (default) or delayref's momentum observer on tau_J")
    args = ap.parse_args(argv)
    scenario = delayref.Scenario.from_toml(cell(args.force), base_dir=ROOT / "scenarios")
    controller = scenario.controller()
    robot = scenario.robot()
    model = delayref.Model.from_urdf(robot["urdf"])
    if args.simulate:
        arm = SimulatedFranka(scenario, args.reflex_at)
        torques_type, errors = SimulatedFranka.Torques, ControlException
    else:
        arm, torques_type, errors = connect(args.robot)
    log, ended = press(arm, torques_type, errors, controller, model, robot["tool"], args.seconds, args.force)
    late = log["force"][log["t"] > 0.75 * args.seconds] if len(log["t"]) else np.array([])
    print(f"{ended}; {len(log['t'])} cycles at 1 kHz")
    if late.size:
        print(f"estimated press force over the last quarter: mean {late.mean():.2f} N (1/α = 10 N)")
    if len(log["tau_rate"]):
        print(f"largest torque change {log['tau_rate'].max():.0f} N·m/s (Franka aborts above about 1000)")
    safety = controller.safety()
    print(f"watchdog: {safety['hold']['reason'] if safety['hold'] else 'no hold'}; "
          f"torque-rate limit clamped {safety['torque_rate_hits']} ticks")
    return {"log": log, "ended": ended, "safety": safety, "arm": arm}


if __name__ == "__main__":
    main()
