#!/bin/sh
# The robot's side of a deployment: stylecast-node, stylecast-sim and the `stylecast` front end
# load no libtorch, every library they load resolves, and each one belongs to a package in
# scripts/robot-packages or to what those depend on (apt's own dependency closure); the
# README's install line lists the same packages. Exit 77 (skipped) without dpkg / apt-cache.
# Usage: robot_runtime_check.sh BIN_DIR PACKAGE_LIST README
set -eu
bin=$1 list=$2 readme=$3
command -v dpkg >/dev/null && command -v apt-cache >/dev/null || { echo "no dpkg/apt-cache: skipped"; exit 77; }
pkgs=$(grep -v '^#' "$list" | tr '\n' ' ' | sed 's/ *$//')
grep -qF "apt-get install --no-install-recommends $pkgs" "$readme" ||
  { echo "FAIL: $readme has no line 'apt-get install --no-install-recommends $pkgs'"; exit 1; }
closure=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks --no-replaces \
          --no-enhances $pkgs | grep '^[a-z0-9]' | sort -u)
status=0
# Every library the three binaries load, and what dpkg says owns each (one dpkg -S for all).
# dpkg knows a file by the path its package ships it at: with a merged /usr that may be
# /lib/... or /usr/lib/..., and the name ldd gives may be a symlink to the file.
candidates() {  # LIB: the paths dpkg may know it by
  real=$(readlink -f "$1")
  printf '%s\n' "$1" "$real" "${real#/usr}" "/usr$1" "$(dirname "$1")/$(basename "$real")"
}
all_libs=$(for b in stylecast-node stylecast-sim stylecast; do ldd "$bin/$b" | awk '/=>/ {print $3}'; done | sort -u)
owners=$(for lib in $all_libs; do candidates "$lib"; done | sort -u | xargs dpkg -S 2>/dev/null || true)
owner_of() {  # LIB -> package, or nothing
  for path in $(candidates "$1"); do
    pkg=$(echo "$owners" | awk -v p="$path" -F': ' '$2 == p {print $1; exit}' | cut -d: -f1)
    [ -n "$pkg" ] && { echo "$pkg"; return; }
  done
}
for b in stylecast-node stylecast-sim stylecast; do
  libs=$(ldd "$bin/$b")
  if echo "$libs" | grep -E 'libtorch|libc10'; then echo "FAIL: $b loads libtorch"; status=1; fi
  if echo "$libs" | grep 'not found'; then echo "FAIL: $b has unresolved libraries"; status=1; fi
  for lib in $(echo "$libs" | awk '/=>/ {print $3}'); do
    pkg=$(owner_of "$lib")
    case "$pkg" in
      "") echo "FAIL: $b loads $lib, which no Debian package owns"; status=1 ;;
      libasan*|libubsan*|liblsan*) ;;  # the sanitizer build's runtime, not a deployment's
      *) echo "$closure" | grep -qx "$pkg" || { echo "FAIL: $b loads $lib from $pkg, not in $list's closure"; status=1; } ;;
    esac
  done
  "$bin/$b" --help >/dev/null || { echo "FAIL: $b --help"; status=1; }
  echo "$b: $(echo "$libs" | grep -c '=>') libraries, all from the robot packages"
done
exit $status
