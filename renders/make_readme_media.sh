#!/usr/bin/env bash
# Regenerate the README's media (small PNGs, < 200 kB each) from the embedded
# default scenario:
#   renders/still.png   one frame of `auv-track render` (both cameras + panel, t = 3 s)
#   renders/figure.png  Fig. 9 analogue: errors inside the self-adjusting bounds
#   renders/remus100-still.png  REMUS 100 tracking its helix (t = 60 s)
# Usage: renders/make_readme_media.sh   (from anywhere; ~20 s; needs EGL or OSMesa)
set -euo pipefail
cd "$(dirname "$0")/.."
AUV_TRACK=${AUV_TRACK:-.venv/bin/auv-track}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

# a run that fails still renders and plots (up to the failure, marked): do not stop on exit code 3
"$AUV_TRACK" run --no-progress --out "$WORK/paper" >/dev/null || [ $? -eq 3 ]
"$AUV_TRACK" render "$WORK/paper" --still renders/still.png --still-time 3 --no-progress
"$AUV_TRACK" figures "$WORK/paper" --out "$WORK/figures" >/dev/null
cp "$WORK/figures/fig09_bounds.png" renders/figure.png

# REMUS 100 on its helix (issue 13): one frame at t = 60 s; the video is
#   auv-track render RUN_DIR --out remus100-tracking.mp4 --fps 15   (~4 min on llvmpipe)
"$AUV_TRACK" run --scenario remus100-tracking --no-progress --out "$WORK/remus" >/dev/null || [ $? -eq 3 ]
"$AUV_TRACK" render "$WORK/remus" --still renders/remus100-still.png --still-time 60 --no-progress

for f in renders/still.png renders/figure.png renders/remus100-still.png; do
    size=$(stat -c %s "$f")
    echo "$f: $size bytes"
    if [ "$size" -gt 200000 ]; then echo "$f is over 200 kB" >&2; exit 1; fi
done
