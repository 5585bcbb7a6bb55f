#!/bin/bash
# CPack's Debian packages of the build (cmake/install.cmake): built into a temporary
# directory, then inspected with dpkg-deb. stylecast (the runtime) holds the node, the
# simulator, the front end and the models as the node reads them, declares the robot packages
# (scripts/robot-packages) as its dependencies and nothing of libtorch; stylecast-ml holds
# stylecast-ml and weights.pt; stylecast-dev the headers, libraries and find_package files.
# Usage: debian_package_check.sh BUILD_DIR SOURCE_DIR. Exit 77 without cpack/dpkg-deb.
set -euo pipefail
build=$1 source=$2
command -v cpack >/dev/null && command -v dpkg-deb >/dev/null || { echo "no cpack/dpkg-deb: skipped"; exit 77; }
work=$(mktemp -d "${TMPDIR:-/tmp}/stylecast-deb.XXXXXX")
trap 'rm -rf "$work"' EXIT
cpack -G DEB -B "$work" --config "$build/CPackConfig.cmake" > "$work/cpack.log" || { cat "$work/cpack.log"; exit 1; }
version=$(dpkg-deb -f "$work"/stylecast_*_amd64.deb Version)
runtime=$work/stylecast_${version}_amd64.deb ml=$work/stylecast-ml_${version}_amd64.deb dev=$work/stylecast-dev_${version}_amd64.deb
status=0
fail() { echo "FAIL: $*"; status=1; }
want=$(grep '^[a-z0-9]' "$source/scripts/robot-packages" | paste -sd, | sed 's/,/, /g')
[ "$(dpkg-deb -f "$runtime" Depends)" = "$want" ] || fail "stylecast Depends '$(dpkg-deb -f "$runtime" Depends)', not '$want'"
dpkg-deb -f "$runtime" Depends | grep -q torch && fail "stylecast depends on libtorch"
dpkg-deb -f "$ml" Depends | grep -q libtorch || fail "stylecast-ml does not declare libtorch"
contents() { dpkg-deb -c "$1" | awk '{print $6}'; }
for f in ./usr/bin/stylecast-node ./usr/bin/stylecast-sim ./usr/bin/stylecast \
         ./usr/share/stylecast/models/bandai-locomotion/weights.bin ./usr/share/stylecast/models/h36m/model.json; do
  contents "$runtime" | grep -qx "$f" || fail "stylecast lacks $f"
done
contents "$runtime" | grep -E 'weights\.pt$|stylecast-ml$' && fail "stylecast holds libtorch files"
for f in ./usr/bin/stylecast-ml ./usr/share/stylecast/models/bandai-locomotion/weights.pt; do
  contents "$ml" | grep -qx "$f" || fail "stylecast-ml lacks $f"
done
for f in ./usr/lib/cmake/stylecast/stylecastConfig.cmake ./usr/lib/libstylecast_transport.a \
         ./usr/include/stylecast/transport/socket.hpp ./usr/share/stylecast/proto/stylecast_msgs.fds; do
  contents "$dev" | grep -qx "$f" || fail "stylecast-dev lacks $f"
done
ls -l "$work"/*.deb | awk '{print $5, $9}' | sed "s|$work/||"
[ $status = 0 ] && echo "ok: stylecast, stylecast-ml and stylecast-dev $version"
exit $status
