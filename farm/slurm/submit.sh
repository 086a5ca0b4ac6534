#!/bin/bash
# Submit render_array.sbatch with one array task per chunk of frames (see that file).
set -euo pipefail
: "${BLEND:?set BLEND}" "${FRAME_START:?set FRAME_START}" "${FRAME_END:?set FRAME_END}"
CHUNK="${CHUNK:-10}"
n=$(( (FRAME_END - FRAME_START + CHUNK) / CHUNK ))
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
exec sbatch --array="0-$(( n - 1 ))" --export=ALL,BLEND,FRAME_START,FRAME_END,CHUNK "$@" "$here/render_array.sbatch"
