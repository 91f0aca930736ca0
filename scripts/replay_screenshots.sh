#!/usr/bin/env bash
# Regenerates docs/replay/<scenario>.png: each bundled scenario run with
# `delayref run --replay`, its replay.html photographed by headless Chromium
# (software WebGL) at one moment of the run. Needs Debian's chromium
# (scripts/test.sh installs it).
set -euo pipefail
cd "$(dirname "$0")/.."
chromium="${DELAYREF_CHROMIUM:-/usr/bin/chromium}"
cargo build --release --quiet
mkdir -p docs/replay
profile="$(mktemp -d)"
trap 'rm -rf "$profile"' EXIT
# shoot SCENARIO_FILE NAME T: run the scenario with its replay into
# out/replay/NAME and photograph the page at T s as docs/replay/NAME.png.
shoot() {
    local out="out/replay/$2"
    ./target/release/delayref run "$1" --out "$out" --replay > /dev/null
    "$chromium" --headless --no-sandbox --disable-gpu --use-angle=swiftshader \
        --enable-unsafe-swiftshader --disable-quic --no-first-run \
        --disable-background-networking --disable-component-update --disable-sync \
        --hide-scrollbars --user-data-dir="$profile" --window-size=1280,800 \
        --virtual-time-budget=5000 --screenshot="docs/replay/$2.png" \
        "file://$PWD/$out/replay.html#t=$3" 2> /dev/null
    echo "docs/replay/$2.png ($(du -h "$out/replay.html" | cut -f1) page)"
}
# scenario and the time shown, s
for entry in polish_ur5e:6 peg_insert_panda:4 heavy_fast_panda:0.35 paper_sdof:4.5; do
    shoot "scenarios/${entry%%:*}.toml" "${entry%%:*}" "${entry##*:}"
done

# The shared UR5 with its vendor meshes (issue 37): polish_ur5e.toml edited
# as app/tests/replay_browser.rs edits it (the vendor_ur5_scenario there),
# the package from example-robot-data in .venv (scripts/test.sh installs it).
prefix="$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix"
vendor="out/replay/polish_ur5_vendor.toml"
mkdir -p out/replay
sed -e "s|urdf = \"../robots/ur5e.urdf\"|urdf = \"$(cd .. && pwd)/shared/robots/ur5_robot.urdf\"\npackages = { example-robot-data = \"$prefix/share/example-robot-data\" }|" \
    -e 's|^# Table top at z = 0.40 m|[tool]\nshape = { type = "sphere", radius = 0.02 }\n\n# Table top at z = 0.40 m|' \
    -e 's|origin = \[-0.55, -0.20, 0.40\]|origin = [0.43, 0.05, 0.40]|' \
    scenarios/polish_ur5e.toml > "$vendor"
shoot "$vendor" polish_ur5_vendor 6
