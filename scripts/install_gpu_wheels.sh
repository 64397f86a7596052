#!/usr/bin/env bash
# On the GPU host: join the parts made by pack_gpu_wheels.sh, check them against their manifest,
# and install every wheel into TARGET with pip, offline and without dependencies (the host's own
# torch, numpy, pandas, ... stay; TARGET comes first on PYTHONPATH).
#   scripts/install_gpu_wheels.sh TARGET PART_DIR_OR_FILE...
# Parts may arrive in separate copies: keep each in a folder that survives between them (e.g.
# /root/stage/part<i>) and call this once all are there. Afterwards:
#   export PYTHONPATH=TARGET:<checkout>/src PATH=TARGET/bin:$PATH
set -euo pipefail
target=${1:?usage: install_gpu_wheels.sh TARGET PART_DIR_OR_FILE...}
shift
wheels=$(mktemp -d)
trap 'rm -rf "$wheels"' EXIT
python3 "$(dirname "$0")/gpu_wheels.py" unpack "$wheels" "$@"
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$target" "$wheels"/*.whl
echo "installed $(ls "$wheels" | wc -l) wheels into $target"
