#!/usr/bin/env bash
# The include rules of the layout (README "Layout"; DESIGN.md section 8) over the tracked
# sources outside tests/: which folder may include which, and which folder alone includes a
# third-party library's headers. Prints every include that breaks a rule; exit 1 when any
# does.
#   tests/layering_check.sh SOURCE_DIR
set -euo pipefail
root="${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
cd "$root"
# Every include line of the sources, as FILE:LINE:#include ...
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cc' '*.h' | grep -v '^tests/')
else
  mapfile -t files < <(find actor coordinator common deploy learner -name '*.cc' -o -name '*.h' | sort)
fi
includes=$(grep -n -H '^#include' "${files[@]}" || true)

# folder prefix @ include prefixes (a regex) it must never include
rules=(
  'common/ @ "(actor|learner|coordinator|deploy)/'
  'actor/ @ "(learner|coordinator|deploy)/'
  'learner/ @ "(actor|coordinator|deploy)/'
  'coordinator/ @ "(actor|learner|deploy)/'
  'common/nn/ @ (<mujoco|"common/sim/)'
  'common/sim/ @ "common/nn/'
  'deploy/robot/ @ "(actor|learner|coordinator|deploy/launch|deploy/analysis|deploy/cli)/'
  'deploy/analysis/ @ "(actor|learner|coordinator|deploy/launch|deploy/robot|deploy/cli)/'
  'deploy/launch/ @ "(deploy/analysis|deploy/robot|deploy/cli)/'
)
# include prefix (a regex) @ the one folder that may include it
owners=(
  '<(fastdds|fastrtps|fastcdr)/ @ common/bus/'
  '<sqlite3\.h> @ common/store/'
  '<GL/osmesa\.h> @ deploy/analysis/'
  '<dnnl @ common/nn/'
)
# The include lines (FILE:LINE:#include ...) that match the regex $1 in a file whose path
# matches the regex $2; a broken pattern ends the check (exit 2).
matches() {
  local rc=0
  grep -E "^$2[^:]*:[0-9]+:#include $1" <<<"$includes" || rc=$?
  [ $rc -le 1 ] || { echo "layering_check: bad pattern '$1'" >&2; exit 2; }
}
bad=0
for r in "${rules[@]}"; do
  dir="${r%% @ *}" pat="${r#* @ }"
  hits=$(matches "$pat" "$dir")
  while IFS= read -r hit; do
    [ -n "$hit" ] || continue
    echo "layering_check: ${hit%%:#include*}: ${dir} must not include ${hit#*:#include }"
    bad=1
  done <<<"$hits"
done
for o in "${owners[@]}"; do
  pat="${o%% @ *}" dir="${o#* @ }"
  hits=$(matches "$pat" "")
  while IFS= read -r hit; do
    [ -n "$hit" ] || continue
    [[ "$hit" == "$dir"* ]] && continue
    echo "layering_check: ${hit%%:#include*}: only ${dir} includes ${hit#*:#include }"
    bad=1
  done <<<"$hits"
done
[ $bad -eq 0 ] && echo "layering_check: ${#files[@]} files follow the include rules"
exit $bad
