#!/usr/bin/env bash
# Every test, Rust and Python: the README's one test command, and what
# .ci/run runs. It installs Debian's chromium when it is missing (the
# replay's browser test), creates (or reuses) the virtual environment .venv
# with maturin, numpy, pytest (and pytest-xdist), mujoco, dask, example-robot-data,
# ur-rtde, pylibfranka, mcap, mcap-ros2-support and cyclonedds from PyPI
# (before the Rust tests: some read example-robot-data's meshes), installs
# the Python package from ./python into .venv, runs the Rust tests (the
# ROS 2 crate's against Cyclone DDS among them, whose peer uses that
# package), and runs pytest. Set DELAYREF_VENV to use another folder.
set -euo pipefail
cd "$(dirname "$0")/.."
test -d ../shared/robots || { echo "../shared is missing beside the checkout" >&2; exit 1; }

# The replay's browser test (tests/replay_browser.rs) drives Debian's
# Chromium headless; it fails, not skips, without it.
if [ -z "${DELAYREF_CHROMIUM:-}" ] && [ ! -x /usr/bin/chromium ]; then
    echo "== Installing Debian's chromium for the replay's browser test"
    sudo_=""
    [ "$(id -u)" -eq 0 ] || sudo_="sudo"
    $sudo_ apt-get install -y -qq chromium >/dev/null 2>&1 \
        || { $sudo_ apt-get update -qq && $sudo_ apt-get install -y -qq chromium >/dev/null; }
fi

echo "== Python: the virtual environment and the packages the tests use"
venv="${DELAYREF_VENV:-.venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
# maturin's build hook calls the `maturin` command of the environment.
export PATH="$(cd "$venv/bin" && pwd):$PATH"
# mujoco is pinned to the version delayref.mujoco and its tests were checked with.
# dask runs the Monte-Carlo example on a local cluster (python/tests/test_dask.py).
# example-robot-data (131 MB) lays out the shared URDFs' ROS package with its
# real meshes, for python/tests/test_packages.py.
# pytest-xdist runs the Python tests on every core (they are independent
# processes' worth of MuJoCo and simulator runs; 157 s on one core, 80 s on two).
# ur-rtde and pylibfranka are the real robot clients, whose APIs
# python/tests/test_client_api.py checks the examples against (their
# manylinux wheels for CPython 3.11 on x86-64 exist; nothing connects).
# mcap and mcap-ros2-support are Foxglove's readers, which
# python/tests/test_mcap.py reads run.mcap back with.
# cyclonedds is the other DDS (rmw_cyclonedds's) that ros2/tests/ talk to.
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check maturin numpy pytest \
    "pytest-xdist==3.9.0" "mujoco==4.0.1" \
    "dask[distributed]==2026.11.0" \
    "example-robot-data==6.0.0" \
    "ur-rtde==1.6.5" "pylibfranka==0.21.3" \
    "mcap==1.6.0" "mcap-ros2-support==0.6.0" \
    "cyclonedds==11.0.1"

echo "== Python: the package from ./python"
# Before the Rust tests: the ROS 2 node's test runs its Cyclone DDS peer on
# it (ros2/peers/robot.py plays delayref.SimulatedRobot). The build uses
# the workspace's target/, as the Rust tests do.
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    --no-build-isolation --force-reinstall --no-deps ./python

echo "== Rust: unit, integration and doc tests"
# The vendor meshes of example-robot-data, installed above, for the tests
# of robots from ROS packages (app/tests/replay_browser.rs).
DELAYREF_ROBOT_DATA="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix"
export DELAYREF_ROBOT_DATA
# With them, delayref-ros2's test against Cyclone DDS on loopback: its peer
# runs on this virtual environment's cyclonedds, with
# ros2/cyclonedds-loopback.xml (no multicast, 127.0.0.1 only). One cargo
# invocation for the three crates, so the library is built once.
DELAYREF_VENV="$(cd "$venv" && pwd)" \
    cargo test --release --all-targets -p delayref -p delayref-app -p delayref-ros2
cargo test --release --doc -p delayref -p delayref-app -p delayref-ros2

echo "== The library without its optional parts (what a robot process embeds)"
cargo check --release -p delayref --no-default-features --lib
# None of the application's or the optional parts' crates may come in.
if cargo tree -p delayref --no-default-features -e normal --prefix none \
    | grep -E '^(clap|plotters|indicatif|rayon|mesh-loader|roxmltree|mcap|cdr-encoding) '; then
    echo "the library without default features depends on the crates above" >&2
    exit 1
fi

echo "== Python: the package's tests"
"$venv/bin/python" -m pytest -q -n auto python/tests
