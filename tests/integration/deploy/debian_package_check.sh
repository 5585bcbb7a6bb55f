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
[[ $(dpkg-deb -f "$runtime" Depends) == *torch* ]] && fail "stylecast depends on libtorch"
[[ $(dpkg-deb -f "$ml" Depends) == *libtorch* ]] || fail "stylecast-ml does not declare libtorch"
# Each package's file list, read once into a file: `dpkg-deb -c | grep -q` fails under pipefail
# whenever grep finds its line and exits before dpkg-deb has written the rest (SIGPIPE; it
# failed so in one CI run).
for p in "$runtime" "$ml" "$dev"; do dpkg-deb -c "$p" | awk '{print $6}' > "$p.list"; done
for f in ./usr/bin/stylecast-node ./usr/bin/stylecast-sim ./usr/bin/stylecast \
         ./usr/share/stylecast/models/bandai-locomotion/weights.bin ./usr/share/stylecast/models/h36m/model.json; do
  grep -qx "$f" "$runtime.list" || fail "stylecast lacks $f"
done
grep -E 'weights\.pt$|stylecast-ml$' "$runtime.list" && fail "stylecast holds libtorch files"
for f in ./usr/bin/stylecast-ml ./usr/share/stylecast/models/bandai-locomotion/weights.pt; do
  grep -qx "$f" "$ml.list" || fail "stylecast-ml lacks $f"
done
for f in ./usr/lib/cmake/stylecast/stylecastConfig.cmake ./usr/lib/libstylecast_transport.a \
         ./usr/include/stylecast/transport/socket.hpp ./usr/share/stylecast/proto/stylecast_msgs.fds; do
  grep -qx "$f" "$dev.list" || fail "stylecast-dev lacks $f"
done
ls -l "$work"/*.deb | awk '{print $5, $9}' | sed "s|$work/||"
[ $status = 0 ] && echo "ok: stylecast, stylecast-ml and stylecast-dev $version"
exit $status
