#!/usr/bin/env bash
# The compile probes of tests/lint/CMakeLists.txt: builds each probe target in the build tree.
#   layer_probes.sh CMAKE BUILD_DIR KIND:TARGET:HEADER...
# KIND `allowed`: the probe must compile; `forbidden*`: it must fail, and because HEADER is not on
# its include path ("HEADER: No such file or directory"), not for some other reason.
set -uo pipefail
cmake="$1" build="$2"
shift 2
failures=0
for probe in "$@"; do
  IFS=: read -r kind target header <<<"$probe"
  out="$("$cmake" --build "$build" --target "$target" 2>&1)"
  rc=$?
  if [ "$kind" = allowed ]; then
    if [ "$rc" -ne 0 ]; then
      echo "FAIL: $target: including \"$header\" must compile (the include view is broken):"
      echo "$out" | tail -20
      failures=$((failures + 1))
    else
      echo "ok: $target compiles #include \"$header\""
    fi
  elif [ "$rc" -eq 0 ]; then
    echo "FAIL: $target: #include \"$header\" compiled: the layer it belongs to is on this target's include path"
    failures=$((failures + 1))
  elif ! grep -qF -- "$header: No such file or directory" <<<"$out"; then
    echo "FAIL: $target: #include \"$header\" failed, but not as a missing header:"
    echo "$out" | tail -20
    failures=$((failures + 1))
  else
    echo "ok: $target cannot include \"$header\""
  fi
done
if [ "$failures" -gt 0 ]; then
  echo "test_layer_probes: $failures probe(s) wrong" >&2
  exit 1
fi
echo "test_layer_probes: $# probes as expected"
