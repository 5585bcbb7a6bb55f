#!/bin/bash
# Installs the build into a temporary prefix (cmake --install), builds examples/cpp against it
# with find_package(stylecast), checks the pkg-config file, then runs the installed simulator
# and node (the node's default model found under PREFIX/share) and the downstream program,
# which must receive windows from the live node. Bounded; every process it starts is stopped.
# Usage: install_downstream_check.sh BUILD_DIR SOURCE_DIR DATA_DIR [CXX [CXXFLAGS]]: CXX and
# CXXFLAGS compile the example as the installed libraries were (the sanitizer build's flags).
# Exit 77 without the data.
set -euo pipefail
build=$1 source=$2 data=$3 cxx=${4:-c++} cxxflags=${5:-}
take=$(ls "$data"/bandai2/dataset-2_walk_normal_*.bvh 2>/dev/null | head -1 || true)
[ -n "$take" ] || { echo "no Bandai-Namco takes in $data/bandai2: skipped"; exit 77; }
work=$(mktemp -d "${TMPDIR:-/tmp}/stylecast-install.XXXXXX")
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
prefix=$work/prefix

cmake --install "$build" --prefix "$prefix" > "$work/install.log"
for f in bin/stylecast-node bin/stylecast-sim bin/stylecast lib/cmake/stylecast/stylecastConfig.cmake \
         lib/pkgconfig/stylecast.pc include/stylecast/transport/socket.hpp include/stylecast/msgs/prediction.pb.h \
         share/stylecast/proto/stylecast_msgs.fds share/stylecast/proto/stylecast/msgs/prediction.proto \
         share/stylecast/models/bandai-locomotion/weights.bin; do
  [ -e "$prefix/$f" ] || { echo "FAIL: cmake --install did not write $f"; exit 1; }
done
pc() { PKG_CONFIG_PATH=$prefix/lib/pkgconfig pkg-config "$@" stylecast; }
[ -e "$(pc --variable=includedir)/stylecast/transport/socket.hpp" ] && [ -e "$(pc --variable=libdir)/libstylecast_transport.a" ] &&
  grep -q -- "-lstylecast_transport" <<< "$(pc --libs)" || { echo "FAIL: pkg-config stylecast gives '$(pc --cflags --libs)'"; exit 1; }

cmake -S "$source/examples/cpp" -B "$work/example" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_CXX_FLAGS="$cxxflags" -DCMAKE_EXE_LINKER_FLAGS="$cxxflags" > "$work/example-configure.log" ||
  { cat "$work/example-configure.log"; echo "FAIL: find_package(stylecast) in examples/cpp"; exit 1; }
cmake --build "$work/example" -j2 > "$work/example-build.log" ||
  { tail -30 "$work/example-build.log"; echo "FAIL: building examples/cpp against the prefix"; exit 1; }

# A sanitizer build's example is not one of this project's executables, which carry the leak
# suppressions of the uninstrumented third-party libraries (tests/sanitizers): give it them.
[ -z "$cxxflags" ] || export LSAN_OPTIONS="suppressions=$source/tests/sanitizers/lsan.supp:print_suppressions=0"

wait_for_file() {  # FILE SECONDS
  for _ in $(seq $(( $2 * 10 ))); do [ -s "$1" ] && return 0; sleep 0.1; done
  echo "FAIL: $1 not written within $2 s"; return 1
}
"$prefix/bin/stylecast-sim" --bvh "$take" --loop --subject walker --pub tcp://127.0.0.1:* \
  --endpoint-file "$work/sim.ep" --quiet > "$work/sim.log" 2>&1 &
pids+=($!)
wait_for_file "$work/sim.ep" 10
"$prefix/bin/stylecast-node" --sub "$(cat "$work/sim.ep")" --pub tcp://127.0.0.1:* \
  --endpoint-file "$work/node.ep" > "$work/node.log" 2>&1 &
pids+=($!)
wait_for_file "$work/node.ep" 20
grep -q "($prefix/share/stylecast/models/bandai-locomotion," "$work/node.log" ||
  { cat "$work/node.log"; echo "FAIL: the installed node did not default to the installed model"; exit 1; }
out=$(timeout 60 "$work/example/window_listener" "$(cat "$work/node.ep")" 3 30) ||
  { echo "$out"; cat "$work/node.log"; echo "FAIL: window_listener received no windows"; exit 1; }
echo "$out"
[ "$(echo "$out" | grep -c '^walker first_frame [0-9]* frames [0-9]* joints ')" = 3 ] ||
  { echo "FAIL: unexpected window_listener output"; exit 1; }
echo "ok: installed, built examples/cpp with find_package(stylecast), 3 windows from the installed node"
