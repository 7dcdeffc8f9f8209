#!/bin/sh
# Rebuilds every file in assets/ with the program itself. Run from the repository root.
# The class list needs the NYUv2 metadata of ../shared/nyuv2 (classMapping40.mat and the
# scene types); the models are trained on generated rooms (seed 7, 800 frames, every fifth
# held out; 30% of them read with instances derived from their labels) and need nothing else.
set -eu
cargo build --release
bin=target/release/support-graph
if [ -d ../shared/nyuv2 ]; then
    "$bin" assets classes --nyu ../shared/nyuv2 --out assets/classes.json
else
    echo "../shared/nyuv2 is missing: keeping assets/classes.json" >&2
fi
"$bin" assets graph-schema --out assets/graph.schema.json
"$bin" train all --data synth:7:800:derived=0.3 --out assets
