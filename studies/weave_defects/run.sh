#!/bin/sh
# The weave defect study (issue 13 item 5): every defect case's conductivity along the warp, along
# the weft and through the thickness, and its change relative to the defect-free cell (none.toml).
# Usage: studies/weave_defects/run.sh [path/to/fibermech [case directory defect...]]   (from the
# repository root); the directory and defects default to this one's (the 2-D study);
# studies/weave3d_defects/run.sh passes its own.
set -e
bin=${1:-target/release/fibermech}
dir=$(dirname "$0")
defects="missing_pick broken_warp broken_fill waviness wrinkle pulled_in_filling separation"
if [ $# -ge 2 ]; then
    dir=$2
    shift 2
    defects="$*"
fi
sweep() {
    "$bin" sweep "$dir/$1.toml" --set 'test.direction=warp,weft,through_thickness' \
        --quantity conductivity_w_per_mk | awk 'NR > 1 { printf "%s ", $2 }'
}
set -- $(sweep none)
ref_warp=$1 ref_weft=$2 ref_tt=$3
printf '| defect | k warp (W/(m K)) | change | k weft | change | k through thickness | change |\n'
printf '|---|---|---|---|---|---|---|\n'
for defect in none $defects; do
    set -- $(sweep $defect)
    [ $# -eq 3 ] || { echo "$defect.toml did not run" >&2; exit 1; }
    awk -v d=$defect -v a=$1 -v b=$2 -v c=$3 -v ra=$ref_warp -v rb=$ref_weft -v rc=$ref_tt 'BEGIN {
        printf "| %s | %.4g | %+.1f %% | %.4g | %+.1f %% | %.4g | %+.1f %% |\n",
            d, a, 100 * (a / ra - 1), b, 100 * (b / rb - 1), c, 100 * (c / rc - 1) }'
done
