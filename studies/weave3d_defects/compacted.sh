#!/bin/sh
# The 3-D weave defect study on a compacted cell (issue 13 items 4 and 5): each case of this
# directory is first pressed through the thickness between rigid platens as lines (the cell's
# 1.0e-4 m fabric, touching platens 1.002e-4 m apart, closed to 9.0e-5 m in 4 steps, μ = 0.2, the
# penalty 1e10 N/m²: a panel closed in its mould to one thickness), its deformed fibers written
# to out/compacted/<defect>/deformed_fibers.json; then the conductivity of that deformed cell
# (`kind = "file"`, the case's own [test] table) is computed in the three directions and the
# table of changes against the compacted defect-free cell is printed (as run.sh does for the
# as-generated cells). The press and conductivity cases it runs are written beside their
# results, so each can be run again alone.
# Usage: studies/weave3d_defects/compacted.sh [path/to/fibermech]   (from the repository root)
set -e
bin=${1:-target/release/fibermech}
dir=$(dirname "$0")
out=$dir/out/compacted
mkdir -p "$out"
defects="missing_pick broken_warp broken_binder broken_fill waviness waviness_binder waviness_weft wrinkle
    pulled_in_filling separation"
press() { # defect: the case up to its [test] table, pressed; then the conductivity case on the result
    sed '/^\[test\]/,$d' "$dir/$1.toml" > "$out/$1_press.toml"
    cat >> "$out/$1_press.toml" <<'TABLES'
[contact]
penalty_stiffness = 1e10           # N/m^2
mu_static = 0.2
mu_kinetic = 0.2

[test]
kind = "weave_compression"
direction = "through_thickness"
final_thickness = 9.0e-5           # m, from the platens touching at 1.002e-4 m
steps = 4
TABLES
    "$bin" run "$out/$1_press.toml" --out "$out/$1" > "$out/$1_press.log" 2>&1 ||
        { tail -1 "$out/$1_press.log" >&2; exit 1; }
    {
        sed '/^\[geometry\]/,$d' "$dir/$1.toml"
        printf '[geometry]\nkind = "file"\npath = "%s/deformed_fibers.json"\n' "$1"
        printf 'overlap_tolerance = 0.5            # of the smaller radius: the press penetrations\n\n'
        sed -n '/^\[test\]/,$p' "$dir/$1.toml"
    } > "$out/$1_conductivity.toml"
}
sweep() {
    "$bin" sweep "$out/$1_conductivity.toml" --set 'test.direction=warp,weft,through_thickness' \
        --quantity conductivity_w_per_mk | awk 'NR > 1 { printf "%s ", $2 }'
}
for defect in none $defects; do
    press $defect
done
set -- $(sweep none)
ref_warp=$1 ref_weft=$2 ref_tt=$3
printf '| defect (compacted to 9.0e-5 m) | k warp (W/(m K)) | change | k weft | change | k through thickness | change | pressure (MPa) |\n'
printf '|---|---|---|---|---|---|---|---|\n'
for defect in none $defects; do
    set -- $(sweep $defect)
    [ $# -eq 3 ] || { echo "$defect: the conductivity did not run" >&2; exit 1; }
    p=$(sed -n 's/.*"final_pressure_pa": *\([-0-9.eE+]*\).*/\1/p' "$out/$defect/summary.json")
    awk -v d=$defect -v a=$1 -v b=$2 -v c=$3 -v ra=$ref_warp -v rb=$ref_weft -v rc=$ref_tt -v p=$p 'BEGIN {
        printf "| %s | %.4g | %+.1f %% | %.4g | %+.1f %% | %.4g | %+.1f %% | %.3g |\n",
            d, a, 100 * (a / ra - 1), b, 100 * (b / rb - 1), c, 100 * (c / rc - 1), p / 1e6 }'
done
