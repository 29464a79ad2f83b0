#!/usr/bin/env bash
# train/device/pack.sh: the packed generator runs from its bundle alone, with no library path
# from the environment, and writes the same episodes as the build's own adpro-task.
#   bash tests/train/device/pack_test.sh REPO BUILD
set -euo pipefail
repo=${1:?repo}; build=${2:?build folder holding tools/adpro-task}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
DEVICE_KIT="$tmp/kit" bash "$repo/train/device/pack.sh" "$build"
mkdir "$tmp/unpacked"
tar -xJf "$tmp/kit/adpro-task.tar.xz" -C "$tmp/unpacked"
bundle="$tmp/unpacked/bundle"
env -i "$bundle/lib/$(cat "$bundle/loader")" --library-path "$bundle/lib" "$bundle/adpro-task" \
  --split validation --first 5 --count 6 --copies mixed --out "$tmp/packed" --log-level warn
"$build/tools/adpro-task" --split validation --first 5 --count 6 --copies mixed --out "$tmp/built" --log-level warn
cmp "$tmp/packed/shard-00000.safetensors" "$tmp/built/shard-00000.safetensors"
echo "pack_test: the packed adpro-task wrote the build's episodes"
