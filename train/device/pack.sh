#!/usr/bin/env bash
# Packs what a training run on the device machine needs and cannot build there: adpro-task
# (the place-twin generator, which links PCL, VTK and Boost) with every shared library it
# loads, its own glibc loader included, as .device-kit/adpro-task.tar.xz (~14 MB; ignored
# by git, carried by the device tool). The training code and the models travel with the tree.
#   bash train/device/pack.sh [BUILD]        (BUILD: a release build folder, default build/release)
# DEVICE_KIT names another folder for the kit (tests/train/device/pack_test.sh).
set -euo pipefail
cd "$(dirname "$0")/../.."
build="${1:-build/release}"
task="$build/tools/adpro-task"
[[ -x "$task" ]] || { echo "pack: no $task; build it first: cmake --preset release && cmake --build --preset release --target adpro-task" >&2; exit 1; }
kit="${DEVICE_KIT:-.device-kit}"
stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
mkdir -p "$stage/bundle/lib" "$kit"
cp "$task" "$stage/bundle/"
# Every library the loader resolves, and the loader itself; libraries are copied, not linked.
deps=$(ldd "$task")
awk '/=> \// { print $3 } $1 ~ /ld-linux/ { print $1 }' <<<"$deps" | sort -u | while read -r lib; do
  cp -L "$lib" "$stage/bundle/lib/"
done
loader=$(basename "$(awk '$1 ~ /ld-linux/ { print $1 }' <<<"$deps" | tail -1)")
echo "$loader" > "$stage/bundle/loader"
# The bundle must run on its own libraries alone: any library the loader took from the
# system instead would be missing on the device machine.
probe=$(mktemp -d)
LD_DEBUG=libs "$stage/bundle/lib/$loader" --library-path "$stage/bundle/lib" "$stage/bundle/adpro-task" \
  --split validation --count 2 --out "$probe" >/dev/null 2>"$probe/ld.log"
if grep 'calling init:' "$probe/ld.log" | grep -v "$stage/bundle/lib/" | grep -q '/'; then
  echo "pack: adpro-task loaded libraries from outside the bundle:" >&2
  grep 'calling init:' "$probe/ld.log" | grep -v "$stage/bundle/lib/" >&2
  rm -rf "$probe"; exit 1
fi
rm -rf "$probe"
XZ_OPT="${XZ_OPT:--T0}" tar -cJf "$kit/adpro-task.tar.xz" -C "$stage" bundle
{ git rev-parse HEAD 2>/dev/null || echo "not a git checkout"; } > "$kit/commit"
echo "pack: $kit/adpro-task.tar.xz $(du -h "$kit/adpro-task.tar.xz" | cut -f1) (adpro-task of $(cat "$kit/commit"))"
