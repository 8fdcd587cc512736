#!/usr/bin/env bash
# The checks that keep the tree's habits (issue 14 §4), run in CI through ctest (label lint):
#   1. formatting: clang-format-14 (Debian 12's) --dry-run --Werror over every C++ source the
#      repository tracks, with the style of .clang-format;
#   2. layering: scripts/check-layers.sh (the folder rules of docs/architecture.md).
#
#   scripts/lint.sh [--format|--layers] [--fix]
#     --format / --layers   run only that check
#     --fix                 reformat the files in place instead of reporting them
# Exits 1 when a check finds something, 2 when a tool is missing.
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root" || exit 2

do_format=1 do_layers=1 fix=0
for a in "$@"; do
  case "$a" in
    --format) do_layers=0 ;;
    --layers) do_format=0 ;;
    --fix) fix=1 ;;
    -h|--help) sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "lint: unknown option '$a' (see --help)" >&2; exit 2 ;;
  esac
done

status=0
if [ "$do_format" -eq 1 ]; then
  fmt=""
  for c in clang-format-14 clang-format; do
    if command -v "$c" >/dev/null 2>&1 && "$c" --version | grep -q 'version 14\.'; then fmt="$c"; break; fi
  done
  if [ -z "$fmt" ]; then
    echo "lint: clang-format 14 not found (Debian 12: apt-get install clang-format, or run scripts/setup.sh)" >&2
    exit 2
  fi
  if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.cc')
  else
    mapfile -t files < <(find shared hal proto rt host sim tools tests bench \
      \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.cc' \) -not -path '*/node_modules/*' | sort)
  fi
  if [ "$fix" -eq 1 ]; then
    "$fmt" -i "${files[@]}"
    echo "lint: formatted ${#files[@]} files"
  else
    out=$("$fmt" --dry-run --Werror "${files[@]}" 2>&1)
    if [ -n "$out" ]; then
      bad=$(printf '%s\n' "$out" | grep -o '^[^:]*:[0-9]*:[0-9]*: error' | cut -d: -f1 | sort -u)
      echo "lint: $(printf '%s\n' "$bad" | wc -l) of ${#files[@]} files are not formatted; run scripts/lint.sh --fix:" >&2
      printf '  %s\n' $bad >&2
      status=1
    else
      echo "lint: ${#files[@]} files formatted"
    fi
  fi
fi
if [ "$do_layers" -eq 1 ]; then
  bash scripts/check-layers.sh "$root" || status=1
fi
exit "$status"
