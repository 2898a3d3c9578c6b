#!/bin/sh
# The 3-D weave defect study (issue 13 items 4 and 5): the 2-D study's script on this directory's
# cases (a 2-layer orthogonal cell, one lumped carbon fiber per yarn).
# Usage: studies/weave3d_defects/run.sh [path/to/fibermech]   (from the repository root)
exec sh "$(dirname "$0")/../weave_defects/run.sh" "${1:-target/release/fibermech}" "$(dirname "$0")" \
    missing_pick broken_warp broken_binder broken_fill waviness waviness_binder waviness_weft wrinkle \
    pulled_in_filling separation
