"""The robot-client examples against the real client packages, ur_rtde and
pylibfranka from PyPI, without a robot: every client class, method and
attribute the examples use, found by parsing their source (ast), is
looked up in the installed package, and each call's arguments are matched
against the signature pybind11 writes into the method's __doc__ (the
compiled methods have no other). No client is ever constructed:
construction connects to a robot.

How a name gets its client type: a parameter's annotation
("rtde_control.RTDEControlInterface", "type[pylibfranka.Torques]"), a
call on a client module's class, or the return type in the signature of
a method called on a typed name (pylibfranka's readOnce returns
"tuple[RobotState, Duration]", so `state, _ = control.readOnce()` types
`state`). A package that cannot be imported fails the test with the
reason; it is never skipped."""

import ast
import importlib
import inspect
import re
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import pytest

from conftest import ROOT

EXAMPLES = ROOT / "python" / "examples"
CLIENT_MODULES = ("rtde_control", "rtde_receive", "pylibfranka")


def client_module(name):
    try:
        return importlib.import_module(name)
    except ImportError as e:  # pragma: no cover - the failure is the report
        pytest.fail(f"{name} cannot be imported on this machine ({e}); scripts/test.sh installs "
                    "ur-rtde and pylibfranka from PyPI, and this check does not run without them")


# --- pybind11 signatures -------------------------------------------------


@dataclass
class Signature:
    """One overload: its parameters after self, (name, has_default), and
    its return type as written."""

    params: List[Tuple[str, bool]]
    returns: str


def split_top(text, sep=","):
    """Splits at `sep` outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "([<{":
            depth += 1
        elif ch in ")]>}":
            depth -= 1
        elif ch == sep and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        cur += ch
    if cur.strip():
        parts.append(cur)
    return [p.strip() for p in parts]


SIGNATURE_LINE = re.compile(r"^(?:\d+\.\s+)?(\w+)\((.*)\)\s*->\s*(.+)$")


def signatures(obj, name):
    """Every overload pybind11 documents for `obj` (a method, or a class's
    __init__) called `name`."""
    doc = inspect.getdoc(obj) or ""
    found = []
    for line in doc.splitlines():
        m = SIGNATURE_LINE.match(line.strip())
        if not m or m.group(1) != name:
            continue
        params = []
        for p in split_top(m.group(2)):
            pname = p.split(":", 1)[0].split("=", 1)[0].strip()
            if pname == "self":
                continue
            params.append((pname, "=" in split_top(p, ":")[-1] if ":" in p else "=" in p))
        found.append(Signature(params, m.group(3).strip()))
    return found


def accepts(sig, positional, keywords):
    names = [n for n, _ in sig.params]
    if positional > len(names) or any(k not in names[positional:] for k in keywords):
        return False
    given = set(names[:positional]) | set(keywords)
    return all(has_default or n in given for n, has_default in sig.params)


def resolve(type_text):
    """A return type as written (pybind11 spells the module,
    'pylibfranka._pylibfranka.RobotState') to the class, if it is a
    client's; a tuple[...] to the list of its items'."""
    type_text = type_text.strip()
    if type_text.startswith("tuple["):
        return [resolve(t) for t in split_top(type_text[len("tuple["):-1])]
    parts = type_text.split(".")
    if parts[0] not in CLIENT_MODULES:
        return None
    obj = client_module(parts[0])
    for p in parts[1:]:
        if p.startswith("_") and hasattr(obj, p):
            obj = getattr(obj, p)
            continue
        obj = getattr(obj, p, None)
        if obj is None:
            return None
    return obj


# --- the examples' use of the clients ------------------------------------


@dataclass
class Use:
    """One use of a client name: a call, an attribute read or write."""

    example: str
    line: int
    what: str  # "Class.method(n args)", "Class.attr", "module.Name"
    problem: Optional[str] = None


@dataclass
class Checker(ast.NodeVisitor):
    example: str
    uses: List[Use] = field(default_factory=list)
    modules: Dict[str, object] = field(default_factory=dict)
    env: Dict[str, object] = field(default_factory=dict)

    def use(self, node, what, problem=None):
        self.uses.append(Use(self.example, node.lineno, what, problem))

    # Names and their types.
    def visit_Import(self, node):
        for a in node.names:
            if a.name in CLIENT_MODULES:
                self.modules[a.asname or a.name] = client_module(a.name)

    def visit_FunctionDef(self, node):
        saved = dict(self.env)
        for a in node.args.args:
            if isinstance(a.annotation, ast.Constant) and isinstance(a.annotation.value, str):
                text = a.annotation.value
                kind = "class" if text.startswith("type[") else "instance"
                cls = resolve(text[5:-1] if kind == "class" else text)
                assert cls is not None, f"{self.example}:{node.lineno}: annotation {text!r} names no client class"
                self.env[a.arg] = (kind, cls)
        self.generic_visit(node)
        self.env = saved

    def visit_Assign(self, node):
        self.visit(node.value)
        typed = self.type_of(node.value)
        for target in node.targets:
            if isinstance(target, ast.Name) and typed is not None and not isinstance(typed, list):
                self.env[target.id] = ("instance", typed)
            elif isinstance(target, ast.Tuple) and isinstance(typed, list):
                for t, cls in zip(target.elts, typed):
                    if isinstance(t, ast.Name) and cls is not None:
                        self.env[t.id] = ("instance", cls)
            else:
                self.visit(target)

    def type_of(self, value):
        """The client type a call returns, from its signature."""
        if not isinstance(value, ast.Call):
            return None
        f = value.func
        if isinstance(f, ast.Name) and self.env.get(f.id, (None,))[0] == "class":
            return self.env[f.id][1]
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
            if f.value.id in self.modules:
                return getattr(self.modules[f.value.id], f.attr, None)
            kind, cls = self.env.get(f.value.id, (None, None))
            if kind == "instance" and hasattr(cls, f.attr):
                sigs = signatures(getattr(cls, f.attr), f.attr)
                return resolve(sigs[0].returns) if sigs else None
        return None

    # Calls and attributes.
    def visit_Call(self, node):
        f = node.func
        positional = len(node.args)
        keywords = [k.arg for k in node.keywords]
        starred = any(isinstance(a, ast.Starred) for a in node.args) or None in keywords
        target = None
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
            if f.value.id in self.modules:
                cls = getattr(self.modules[f.value.id], f.attr, None)
                target = (f"{f.value.id}.{f.attr}", cls, "__init__", cls is not None)
            elif self.env.get(f.value.id, (None,))[0] == "instance":
                cls = self.env[f.value.id][1]
                target = (f"{cls.__name__}.{f.attr}", cls, f.attr, hasattr(cls, f.attr))
        elif isinstance(f, ast.Name) and self.env.get(f.id, (None,))[0] == "class":
            cls = self.env[f.id][1]
            target = (f"{cls.__name__}", cls, "__init__", True)
        if target is not None:
            what, cls, method, exists = target
            label = f"{what}({positional} positional{', ' + ', '.join(keywords) if keywords else ''})"
            if not exists:
                self.use(node, label, f"{what} does not exist in the installed package")
            else:
                sigs = signatures(getattr(cls, method), method)
                if not sigs:
                    self.use(node, label, f"{what}: no signature in its __doc__ to check against")
                elif not starred and not any(accepts(s, positional, keywords) for s in sigs):
                    shown = "; ".join("(" + ", ".join(n for n, _ in s.params) + ")" for s in sigs)
                    self.use(node, label, f"{what} takes {shown}")
                else:
                    self.use(node, label)
            for a in node.args:
                self.visit(a)
            for k in node.keywords:
                self.visit(k.value)
            if not (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)):
                self.visit(f)
            return
        self.generic_visit(node)

    def visit_Attribute(self, node):
        if isinstance(node.value, ast.Name):
            name = node.value.id
            if name in self.modules:
                ok = hasattr(self.modules[name], node.attr)
                self.use(node, f"{name}.{node.attr}", None if ok else f"{name}.{node.attr} does not exist")
                return
            kind, cls = self.env.get(name, (None, None))
            if kind == "instance":
                what = f"{cls.__name__}.{node.attr}"
                attr = inspect.getattr_static(cls, node.attr, None)
                if attr is None:
                    self.use(node, what, f"{what} does not exist in the installed package")
                elif isinstance(node.ctx, ast.Store) and not (isinstance(attr, property) and attr.fset):
                    self.use(node, what + " (set)", f"{what} cannot be set")
                else:
                    self.use(node, what + (" (set)" if isinstance(node.ctx, ast.Store) else ""))
                return
        self.generic_visit(node)


def check_source(name, source):
    c = Checker(name)
    c.visit(ast.parse(source))
    return c.uses


def check_example(name):
    return check_source(name, (EXAMPLES / f"{name}.py").read_text())


def report(uses):
    return "\n".join(f"{u.example}:{u.line}: {u.what}: {u.problem}" for u in uses if u.problem)


# The calls and attributes each example makes of its client, as found by
# the parse (the closing note lists them); a change to an example that
# adds or drops one must change this list too.
UR_RTDE = {
    "rtde_control.RTDEControlInterface(1 positional)",
    "rtde_receive.RTDEReceiveInterface(1 positional)",
    "RTDEControlInterface.zeroFtSensor(0 positional)",
    "RTDEControlInterface.initPeriod(0 positional)",
    "RTDEReceiveInterface.isProtectiveStopped(0 positional)",
    "RTDEReceiveInterface.getActualQ(0 positional)",
    "RTDEReceiveInterface.getActualQd(0 positional)",
    "RTDEReceiveInterface.getActualTCPForce(0 positional)",
    "RTDEControlInterface.servoJ(6 positional)",
    "RTDEControlInterface.waitPeriod(1 positional)",
    "RTDEControlInterface.servoStop(0 positional)",
    "RTDEControlInterface.stopScript(0 positional)",
}
FRANKA = {
    "pylibfranka.Robot(1 positional)",
    "pylibfranka.Torques",
    "pylibfranka.ControlException",
    "Robot.start_torque_control(0 positional)",
    "ActiveControlBase.readOnce(0 positional)",
    "RobotState.q",
    "RobotState.dq",
    "RobotState.O_F_ext_hat_K",
    "RobotState.tau_J",
    "Torques(1 positional)",
    "Torques.motion_finished (set)",
    "ActiveControlBase.writeOnce(1 positional)",
}


def test_ur_rtde_example_uses_ur_rtdes_real_api():
    uses = check_example("ur_rtde_polish")
    assert report(uses) == ""
    assert {u.what for u in uses} == UR_RTDE


def test_franka_example_uses_pylibfrankas_real_api():
    uses = check_example("franka_press")
    assert report(uses) == ""
    assert {u.what for u in uses} == FRANKA


def test_the_check_finds_a_wrong_call():
    # The mistakes a renamed method or a changed signature would make.
    source = '''
import pylibfranka

def loop(control: "rtde_control.RTDEControlInterface", receive: "rtde_receive.RTDEReceiveInterface",
         robot: "pylibfranka.Robot"):
    control.servoJ([0.0] * 6, 0.0, 0.0, 0.002, 0.1)
    control.servoStop(a=1.0)
    control.servoStop(deceleration=1.0)
    receive.getActualTcpForce()
    active = robot.start_torque_control()
    state, _ = active.readOnce()
    state.tau_j
    pylibfranka.Torque([0.0] * 7)
    pylibfranka.Robot()
'''
    problems = {u.what: u.problem for u in check_source("wrong", source) if u.problem}
    assert set(problems) == {
        "RTDEControlInterface.servoJ(5 positional)",
        "RTDEControlInterface.servoStop(0 positional, deceleration)",
        "RTDEReceiveInterface.getActualTcpForce(0 positional)",
        "RobotState.tau_j",
        "pylibfranka.Torque(1 positional)",
        "pylibfranka.Robot(0 positional)",
    }, problems
    assert "takes (arg0, arg1, arg2, arg3, arg4, arg5)" in problems["RTDEControlInterface.servoJ(5 positional)"]
    assert "takes (robot_ip_address, realtime_config)" in problems["pylibfranka.Robot(0 positional)"]


def simulated_methods(cls):
    return {n: m for n, m in vars(cls).items() if inspect.isfunction(m) and not n.startswith("_")}


def test_the_simulated_clients_mirror_the_real_ones():
    """SimulatedUR and SimulatedFranka, which CI runs the loops against,
    define only methods the real classes have, taking what the real ones
    take (after self, the same number of parameters)."""
    import importlib.util

    def load(name):
        spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    rc, rr, fr = (client_module(m) for m in CLIENT_MODULES)
    checked = []
    for sim, real in [(load("ur_rtde_polish").SimulatedUR, [rc.RTDEControlInterface, rr.RTDEReceiveInterface]),
                      (load("franka_press").SimulatedFranka, [fr.Robot, fr.ActiveControlBase])]:
        for name, method in simulated_methods(sim).items():
            owner = next((r for r in real if hasattr(r, name)), None)
            assert owner is not None, f"{sim.__name__}.{name} is no method of {[r.__name__ for r in real]}"
            ours = len(inspect.signature(method).parameters) - 1
            theirs = {len(s.params) for s in signatures(getattr(owner, name), name)}
            assert ours in theirs, f"{sim.__name__}.{name} takes {ours}, {owner.__name__}.{name} {theirs}"
            checked.append(f"{owner.__name__}.{name}")
    franka = load("franka_press")
    for ours, theirs in [(franka._State, fr.RobotState), (franka._Torques, fr.Torques)]:
        sample = ours([0.0] * 7) if ours is franka._Torques else ours([0.0] * 7, [0.0] * 7, [0.0] * 6, [0.0] * 7)
        for attr in vars(sample):
            assert inspect.getattr_static(theirs, attr, None) is not None, f"{theirs.__name__}.{attr}"
            checked.append(f"{theirs.__name__}.{attr}")
    assert len(checked) == 19, checked
