#!/usr/bin/env bash
# The tree's C++ is as .clang-format says: clang-format-14 --dry-run -Werror over every
# tracked .cc / .h (every one under the source folders when this is not a git checkout).
# Prints each file that differs; exit 1 when any does, 2 without clang-format-14.
#   tests/format_check.sh SOURCE_DIR
set -euo pipefail
root="${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
cd "$root"
command -v clang-format-14 >/dev/null || { echo "format_check: clang-format-14 is not installed (deploy/install-deps.sh)" >&2; exit 2; }
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cc' '*.h')
else
  mapfile -t files < <(find actor coordinator common deploy learner tests -name '*.cc' -o -name '*.h' | sort)
fi
bad=0
for f in "${files[@]}"; do
  [ -f "$f" ] || continue
  if ! clang-format-14 --style=file --dry-run -Werror "$f" >/dev/null 2>&1; then
    echo "format_check: $f differs from .clang-format (clang-format-14 -i --style=file $f)"
    bad=1
  fi
done
[ $bad -eq 0 ] && echo "format_check: ${#files[@]} files formatted"
exit $bad
