#!/bin/sh
# The 3-D weave defect study on a compacted cell (issue 13 items 4 and 5): each case of this
# directory is first pressed through the thickness between rigid platens as lines (the cell's
# 1.0e-4 m fabric, touching platens 1.002e-4 m apart, closed to 9.0e-5 m in 4 steps, μ = 0.2, the
# penalty 1e10 N/m²: a panel closed in its mould to one thickness), its deformed fibers written
# to out/compacted/<defect>/deformed_fibers.json; then the conductivity of that deformed cell
# (`kind = "file"`, the case's own [test] table) is computed in the three directions and the
# table of changes against the compacted defect-free cell is printed by the 2-D study's script
# (as run.sh does for the as-generated cells), after a table of the presses' final pressures.
# The press (<defect>.press.toml) and conductivity (<defect>.toml) cases it runs are written to
# out/compacted/ beside their results, so each can be run again alone.
# Usage: studies/weave3d_defects/compacted.sh [path/to/fibermech]   (from the repository root)
set -e
bin=${1:-target/release/fibermech}
dir=$(dirname "$0")
out=$dir/out/compacted
mkdir -p "$out"
defects="missing_pick broken_warp broken_binder broken_fill waviness waviness_binder waviness_weft wrinkle
    pulled_in_filling separation"
press() { # defect: the case up to its [test] table, pressed; then the conductivity case on the result
    sed '/^\[test\]/,$d' "$dir/$1.toml" > "$out/$1.press.toml"
    cat >> "$out/$1.press.toml" <<'TABLES'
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
    "$bin" run "$out/$1.press.toml" --out "$out/$1" > "$out/$1.press.log" 2>&1 ||
        { tail -1 "$out/$1.press.log" >&2; exit 1; }
    {
        sed '/^\[geometry\]/,$d' "$dir/$1.toml"
        printf '[geometry]\nkind = "file"\npath = "%s/deformed_fibers.json"\n' "$1"
        printf 'overlap_tolerance = 0.5            # of the smaller radius: the press penetrations\n\n'
        sed -n '/^\[test\]/,$p' "$dir/$1.toml"
    } > "$out/$1.toml"
}
# A summary key of a press (empty where absent: no fabric_thickness_m for cut yarns, README).
key() { sed -n "s/.*\"$2\": *\\([-0-9.eE+]*\\).*/\\1/p" "$out/$1/summary.json"; }
printf '| defect | pressure at 9.0e-5 m (MPa) | fabric thickness (m) |\n|---|---|---|\n'
for defect in none $defects; do
    press $defect
    awk -v d=$defect -v p="$(key $defect final_pressure_pa)" -v t="$(key $defect fabric_thickness_m)" \
        'BEGIN { printf "| %s | %.3g | %s |\n", d, p / 1e6, t == "" ? "– (cut yarns)" : sprintf("%.4g", t) }'
done
echo
# The conductivity table of the deformed cells, as for the as-generated ones.
exec sh "$dir/../weave_defects/run.sh" "$bin" "$out" $defects
