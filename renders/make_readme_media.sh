#!/usr/bin/env bash
# Regenerate the README's media (small PNGs, < 200 kB each) from the embedded
# default scenario:
#   renders/still.png   one frame of `auv-track render` (both cameras + panel, t = 3 s)
#   renders/figure.png  Fig. 9 analogue: errors inside the self-adjusting bounds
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

for f in renders/still.png renders/figure.png; do
    size=$(stat -c %s "$f")
    echo "$f: $size bytes"
    if [ "$size" -gt 200000 ]; then echo "$f is over 200 kB" >&2; exit 1; fi
done
