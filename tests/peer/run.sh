#!/usr/bin/env bash
# dvrlab's CPU renderer against VTK's vtkFixedPointVolumeRayCastMapper, and dvrlab's GPU ray
# caster (--backend gpu-raycast, on lavapipe without a GPU) against VTK's
# vtkGPUVolumeRayCastMapper (on llvmpipe), on the same work, in one
# run: Marschner–Lobb 256³ (float) and data/engine.nrrd, 512×512, a perspective view
# from the (1,1,1) diagonal fitted as VTK's ResetCamera fits it (30°), a step of half a voxel,
# the ramp TF; composite, Phong-shaded composite and MIP. VTK comes from PyPI into a virtual
# environment (target/vtk-venv) and renders offscreen with EGL on Mesa. Prints both tools'
# median ms per frame, the ratio, and the PSNR of dvrlab's image against VTK's (the images are
# in target/peer/). Neither side does less work: dvrlab terminates rays at 1 − 1/255 (VTK's
# fixed-point mapper stops near 0.992) and both shade with the same Phong terms. Each row
# takes the median of RUNS (default 3) runs of each tool, alternating, each run the median of
# FRAMES frames. A benchmark, not a test: FRAMES (default 5), THREADS (default 2), RUNS,
# SIDES (default "cpu gpu").
set -euo pipefail
cd "$(dirname "$0")/../.."
frames="${FRAMES:-5}"
threads="${THREADS:-2}"
runs="${RUNS:-3}"
# Mesa wants a private runtime folder (else it warns on every start).
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
# One set of Phong terms: dvrlab's I_a 0.3, I_p 0.7, k_d 1, k_s 0.4, n 20 are VTK's ambient
# 0.3, diffuse 0.7, specular 0.28, power 20.
dvrlab_phong=(--shading phong --ambient 0.3 --diffuse 1 --specular 0.4 --shininess 20)
vtk_phong=0.3,0.7,0.28,20
termination=0.996078431 # 1 − 1/255
venv="${VTK_VENV:-target/vtk-venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import vtk" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet vtk
fi
cargo build --release --quiet
dvrlab=target/release/dvrlab
out=target/peer
mkdir -p "$out"
echo "on $(RAYON_NUM_THREADS="$threads" "$dvrlab" bench --machine)"
printf "%-22s %-10s %-6s %10s %10s %7s %10s  %s\n" volume mode side "dvrlab ms" "VTK ms" ratio "PSNR" "dvrlab samples"
# The median of the numbers given.
median() {
  printf "%s\n" "$@" | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}
# One row: $1 the volume, $2 its name, $3 the mode, $4 cpu or gpu.
row() {
  local vol="$1" name="$2" mode="$3" side="$4" flags=() backend=() mapper=fixed-point
  case "$mode" in
    composite) flags=(--early-termination "$termination") ;;
    phong) flags=(--early-termination "$termination" "${dvrlab_phong[@]}") ;;
    mip) flags=(--mode mip) ;;
  esac
  if [ "$side" = gpu ]; then
    backend=(--backend gpu-raycast)
    mapper=gpu
  fi
  local ours theirs d v psnr samples ds=() vs=()
  for _ in $(seq "$runs"); do
    ours="$(RAYON_NUM_THREADS="$threads" LP_NUM_THREADS="$threads" "$dvrlab" render --volume "$vol" \
      --tf ramp --azimuth 45 --elevation 35.26439 --size 512x512 --step 0.5 --frames "$frames" \
      --quiet --out "$out/$name-$mode-$side-dvrlab.png" "${flags[@]}" "${backend[@]}")"
    theirs="$(LP_NUM_THREADS="$threads" "$venv/bin/python" tests/peer/vtk_peer.py \
      --raw "$out/$name.raw" --dims "$dims" --spacing "$spacing" --mode "$mode" \
      --frames "$frames" --threads "$threads" --mapper "$mapper" --phong "$vtk_phong" \
      --out "$out/$name-$mode-$side-vtk.png")"
    ds+=("$(grep -o 'median [0-9.]*' <<<"$ours" | cut -d' ' -f2)")
    vs+=("$(grep -o 'median [0-9.]*' <<<"$theirs" | cut -d' ' -f2)")
  done
  d="$(median "${ds[@]}")"
  v="$(median "${vs[@]}")"
  psnr="$("$dvrlab" compare "$out/$name-$mode-$side-dvrlab.png" "$out/$name-$mode-$side-vtk.png" | cut -d, -f1)"
  samples="$(grep -o '[0-9]* samples' <<<"$ours")"
  printf "%-22s %-10s %-6s %10.1f %10.1f %7.2f %10s  %s\n" "$name" "$mode" "$side" "$d" "$v" \
    "$(awk -v a="$d" -v b="$v" 'BEGIN { print a / b }')" "${psnr#PSNR }" "$samples"
}
sides="${SIDES:-cpu gpu}"
for vol in marschner-lobb:256 data/engine.nrrd; do
  name="$(basename "$vol" .nrrd | tr ':' '-')"
  read -r _ dims _ spacing < <("$dvrlab" volume --volume "$vol" --out "$out/$name.raw")
  for side in $sides; do
    for mode in composite phong mip; do
      row "$vol" "$name" "$mode" "$side"
    done
  done
done
echo "ratio = dvrlab ms / VTK ms (the target is at most 0.5); medians of $runs alternating runs of"
echo "$frames frames each; $threads threads; images in $out/"
echo "cpu: the CPU renderers; gpu: dvrlab's GPU ray caster and VTK's GPU mapper (the adapter"
echo "both use: Mesa's lavapipe and llvmpipe where there is no GPU)"
