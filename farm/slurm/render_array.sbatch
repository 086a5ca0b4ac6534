#!/bin/bash
# Slurm array job: render a Blender scene holding Tetra Convexify volumes frame-parallel.
# Array task i renders frames FRAME_START + i*CHUNK .. (that + CHUNK - 1), capped at FRAME_END,
# with one Blender: `blender -b scene.blend -P farm/render_frames.py -- --frames A B --out OUTPUT`
# (MODE=volume, the default: the volumes through Render Volume to Image) or
# `blender -b scene.blend -o OUTPUT -F FORMAT -f A..B` (MODE=scene: Blender's own render).
#
#   BLEND=/shared/shot/scene.blend FRAME_START=1 FRAME_END=250 CHUNK=10 \
#       farm/slurm/submit.sh            # computes --array=0-24 and calls sbatch
#
# Environment: BLEND (required), FRAME_START, FRAME_END (required), CHUNK (default 10),
# OUTPUT (default //render/frame_####, relative to the .blend), FORMAT (PNG or OPEN_EXR),
# MODE (volume or scene), SCRIPT (default: render_frames.py next to this file's farm/ folder;
# set it on clusters that copy the batch script), BLENDER (default: blender on PATH). A packed series travels inside the .blend; a series
# with relative paths needs its step files next to the .blend on storage every node mounts.
#SBATCH --job-name=tetra-render
#SBATCH --output=tetra-render-%A_%a.log
#SBATCH --cpus-per-task=4
#SBATCH --mem=16G
#SBATCH --time=02:00:00
##SBATCH --gres=gpu:1          # the volume is drawn with the GPU module: ask for a GPU node
set -euo pipefail

: "${BLEND:?set BLEND to the .blend to render}"
: "${FRAME_START:?set FRAME_START}"
: "${FRAME_END:?set FRAME_END}"
: "${SLURM_ARRAY_TASK_ID:?run as an array job (sbatch --array=0-N)}"
CHUNK="${CHUNK:-10}"
OUTPUT="${OUTPUT:-//render/frame_####}"
FORMAT="${FORMAT:-PNG}"
BLENDER="${BLENDER:-blender}"
MODE="${MODE:-volume}"
SCRIPT="${SCRIPT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/render_frames.py}"

if ! [[ "$CHUNK" =~ ^[1-9][0-9]*$ ]]; then
    echo "error: CHUNK must be a positive integer, got '$CHUNK'" >&2
    exit 2
fi
first=$(( FRAME_START + SLURM_ARRAY_TASK_ID * CHUNK ))
last=$(( first + CHUNK - 1 ))
if (( last > FRAME_END )); then last=$FRAME_END; fi
if (( first > FRAME_END )); then
    echo "task $SLURM_ARRAY_TASK_ID: no frames left (range $FRAME_START-$FRAME_END, chunk $CHUNK)"
    exit 0
fi
echo "task $SLURM_ARRAY_TASK_ID: frames $first..$last of $BLEND"
case "$MODE" in
    scene)  exec "$BLENDER" -b "$BLEND" -o "$OUTPUT" -F "$FORMAT" -f "$first..$last" ;;
    volume) ext=.png; [[ "$FORMAT" == OPEN_EXR ]] && ext=.exr
            exec "$BLENDER" -b "$BLEND" -P "$SCRIPT" -- --frames "$first" "$last" --out "$OUTPUT$ext" ;;
    *)      echo "error: MODE must be volume or scene, got '$MODE'" >&2; exit 2 ;;
esac
