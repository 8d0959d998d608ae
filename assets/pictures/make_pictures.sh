#!/usr/bin/env bash
# Remakes the README's pictures in assets/pictures/ from scratch: anyone can rerun it.
#   recording.png       the coarse paper brake's recording to 1 s (through breakaway), in
#                       Rerun's web viewer
#   road_test.png       `groan analyze` of the synthetic road test, its recording
#   fig13_velocities.png, fig14_phase_diagram.png, fig23b_spectrogram.png
#                       figures the same run draws into its folder (DIR/figures/)
#   road_test_spectrogram.png  a figure of `groan analyze --figures`
# Builds groan in release, then takes about 10 minutes on 2 cores (the run, the reduced
# model's modes on the first run, and two screenshots); screenshots need chromium and node
# (installed by rrd_screenshot.sh where missing).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$root/target}
cargo build --release --quiet
groan=$CARGO_TARGET_DIR/release/groan
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# the coarse brake to 1 s: quiet, breakaway at about 0.66 s, the aperiodic stage after it
"$groan" run cases/creep_groan_downhill.toml --refinement coarse --end-time 1.0 --out "$work/run" \
  --save "$work/run.rrd" >/dev/null 2>"$work/run.log" || { cat "$work/run.log"; exit 1; }
for f in fig13_velocities fig14_phase_diagram fig23b_spectrogram; do
  cp "$work/run/figures/$f.png" "$here/$f.png"
done
"$here/rrd_screenshot.sh" "$work/run.rrd" "$here/recording.png" 60000

# the synthetic road test shipped in assets/road_test/
"$groan" analyze assets/road_test/synthetic_creep_groan.csv --save "$work/road.rrd" --figures "$work/road" >/dev/null
cp "$(ls "$work"/road/*spectrogram.png | head -1)" "$here/road_test_spectrogram.png"
"$here/rrd_screenshot.sh" "$work/road.rrd" "$here/road_test.png" 30000
ls -l "$here"/*.png
