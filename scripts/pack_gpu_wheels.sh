#!/usr/bin/env bash
# Download the wheels the GPU host lacks (scripts/gpu_host_packages.txt: CPython 3.12, manylinux
# x86-64, no dependencies: the list is the closure) and pack them into parts of at most 55 MiB.
#   scripts/pack_gpu_wheels.sh OUT_DIR [PACKAGE_LIST]
# OUT_DIR should be inside the checkout and ignored by git (e.g. .whl/gpu); it gets
# OUT_DIR/wheels/*.whl (the downloads) and OUT_DIR/parts/part<i>/ (what travels, one folder a copy).
# On the host: scripts/install_gpu_wheels.sh TARGET PART_DIR... (see there).
set -euo pipefail
out=${1:?usage: pack_gpu_wheels.sh OUT_DIR [PACKAGE_LIST]}
list=${2:-$(dirname "$0")/gpu_host_packages.txt}
mkdir -p "$out/wheels"
platforms=()
for p in manylinux_2_39 manylinux_2_35 manylinux_2_34 manylinux_2_31 manylinux_2_28 manylinux_2_27 manylinux_2_24 \
         manylinux_2_17 manylinux2014 manylinux1; do platforms+=(--platform "${p}_x86_64"); done
grep -vE '^\s*(#|$)' "$list" | while read -r req; do
  if ! python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
      --abi cp312 --abi abi3 --abi none "${platforms[@]}" --platform any -d "$out/wheels" "$req" 2>/dev/null; then
    # no wheel on the index (a pure-Python package published as an sdist only): build one here;
    # a wheel that is not py3-none-any would not run on the host, so refuse it
    python3 -m pip wheel -q --no-deps -w "$out/wheels" "$req"
    name=$(echo "${req%%==*}" | tr '-' '_')
    ls "$out/wheels" | grep -i "^${name}-.*-py3-none-any.whl$" >/dev/null \
      || { echo "$req: built a wheel that is not pure Python" >&2; exit 1; }
  fi
done
python3 "$(dirname "$0")/gpu_wheels.py" pack "$out/wheels" "$out/parts" --part-mib "${PART_MIB:-55}"
du -sh "$out"/parts/part*
