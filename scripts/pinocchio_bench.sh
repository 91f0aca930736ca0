#!/usr/bin/env bash
# Builds scripts/pinocchio_bench.cpp against the Pinocchio of `pip install pin`
# (-O3 -march=native, as in the reference timings) and runs it on the shared
# Panda and UR5 and the bundled arms.
set -euo pipefail
cd "$(dirname "$0")/.."
prefix=$(python3 -c "import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__path__[0]), 'cmeel.prefix'))")
test -d /usr/include/eigen3 || { echo "needs: apt-get install libeigen3-dev" >&2; exit 1; }
# Pinocchio's joint variant has 25 types: raise boost::mpl's and boost::fusion's limits as its CMake config does.
g++ -std=c++17 -O3 -march=native -DNDEBUG -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DBOOST_FUSION_INVOKE_PROCEDURE_MAX_ARITY=12 -DBOOST_FUSION_INVOKE_FUNCTION_OBJECT_MAX_ARITY=12 -I"$prefix/include" -I/usr/include/eigen3 \
  scripts/pinocchio_bench.cpp -o /tmp/pinocchio_bench \
  -L"$prefix/lib" -Wl,-rpath,"$prefix/lib" -lpinocchio_default -lboost_filesystem -lboost_serialization
for spec in "../shared/robots/panda.urdf panda_hand_tcp" "../shared/robots/ur5_robot.urdf tool0" \
            "robots/ur5e.urdf tool0" "robots/panda_arm.urdf panda_flange"; do
  set -- $spec
  python3 scripts/pinocchio_export.py "$1" "$2" /tmp/pinocchio_model.txt
  printf '%s: ' "$1"
  /tmp/pinocchio_bench /tmp/pinocchio_model.txt
done
