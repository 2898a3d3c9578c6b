#!/bin/sh
# The seeds' four plain-weave variants (issue 13 item 5): as-generated, tightened, through-thickness
# compressed and in-plane compressed (a fixed confinement gap, and a 1 MPa clamp), each one's in-plane (warp) conductivity normalised to the
# as-generated cell's. Deforms the cell (weave_tighten, weave_compression), writing
# out/<variant>/deformed_fibers.json, then runs each conductivity case on it.
# Usage: studies/weave_variants/run.sh [path/to/fibermech]   (from the repository root)
set -e
bin=${1:-target/release/fibermech}
dir=$(dirname "$0")
k_of() { sed -n 's/.*"conductivity_w_per_mk": *\([-0-9.eE+]*\).*/\1/p' "$1/summary.json"; }
"$bin" run "$dir/conductivity_as_generated.toml" --out "$dir/out/as_generated_k" > /dev/null 2>&1
k_ref=$(k_of "$dir/out/as_generated_k")
printf '| variant | k warp (W/(m K)) | normalised |\n|---|---|---|\n'
printf '| as-generated | %s | 1 |\n' "$k_ref"
for variant in tightened compressed_through_thickness compressed_in_plane compressed_in_plane_clamped; do
    case $variant in
        tightened) deform=tighten_plain_2x2_carbon ;;
        *) deform=compress_${variant#compressed_}_2x2_carbon ;;
    esac
    if ! "$bin" run "$dir/$deform.toml" --out "$dir/out/$variant" > "$dir/out/$variant.log" 2>&1; then
        printf '| %s | not run: %s | |\n' "$variant" "$(tail -1 "$dir/out/$variant.log" | cut -c1-120)"
        continue
    fi
    "$bin" sweep "$dir/conductivity_$variant.toml" --set "test.reference_conductivity=$k_ref" \
        --quantity conductivity_w_per_mk,normalized_conductivity |
        awk -v v=$variant 'NR > 1 { printf "| %s | %s | %s |\n", v, $2, $3 }'
done
# The in-plane compressed cells along the weft, across the press (the square as-generated cell
# conducts the same along the weft as along the warp: k_ref).
for variant in compressed_in_plane compressed_in_plane_clamped; do
    if [ -f "$dir/out/$variant/deformed_fibers.json" ]; then
        "$bin" sweep "$dir/conductivity_$variant.toml" --set test.direction=weft \
            --quantity conductivity_w_per_mk |
            awk -v r="$k_ref" -v v=$variant 'NR > 1 { printf "| %s, k weft | %s | %.4f |\n", v, $2, $2 / r }'
    fi
done
# The same chain as particles (as-generated and tightened).
"$bin" run "$dir/conductivity_as_generated_particle.toml" --out "$dir/out/as_generated_particle_k" > /dev/null 2>&1
k_ref=$(k_of "$dir/out/as_generated_particle_k")
printf '| as-generated, particles | %s | 1 |\n' "$k_ref"
"$bin" run "$dir/tighten_plain_2x2_carbon_particle.toml" --out "$dir/out/tightened_particle" > /dev/null 2>&1
"$bin" sweep "$dir/conductivity_tightened_particle.toml" --set "test.reference_conductivity=$k_ref" \
    --quantity conductivity_w_per_mk,normalized_conductivity |
    awk 'NR > 1 { printf "| tightened, particles | %s | %s |\n", $2, $3 }'
# The in-plane compressed cells as particles (a fixed gap, and the 1 MPa clamp), along the warp and
# along the weft.
for variant in compressed_in_plane compressed_in_plane_clamped; do
    deform=compress_${variant#compressed_}_2x2_carbon_particle
    "$bin" run "$dir/$deform.toml" --out "$dir/out/${variant}_particle" > /dev/null 2>&1
    "$bin" sweep "$dir/conductivity_${variant}_particle.toml" --set test.direction=warp,weft \
        --quantity conductivity_w_per_mk |
        awk -v r="$k_ref" -v v=$variant 'NR > 1 { printf "| %s, particles, k %s | %s | %.4f |\n", v, $1, $2, $2 / r }'
done
