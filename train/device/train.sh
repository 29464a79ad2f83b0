#!/usr/bin/env bash
# One training run on the device machine (train/device/README.md), in one `run` call:
#   1. unpacks .device-kit/adpro-task.tar.xz (bash train/device/pack.sh made it here);
#   2. generates the place-twin episodes there, JOBS generators side by side (each episode
#      depends only on its split and index, so the shards are those one generator writes);
#   3. trains with train/train.py on the GPU for TRAIN_MINUTES, passing every argument of
#      this script on to it (the network's size, --init-from, the learning rate, the seed);
#   4. writes the model (model.safetensors, config.json, training_history.json,
#      training_curve.png) and the log to $OUT/model and $OUT.
# Environment: TRAIN_EPISODES (default 100000), VALIDATION_EPISODES (1024), TRAIN_MINUTES (7),
# JOBS (the CPUs), DEVICE (cuda), WORK (a scratch folder, /tmp/adpro-train).
# Locally, to check it end to end on the CPU: OUT=/tmp/out DEVICE=cpu TRAIN_EPISODES=2048
# TRAIN_MINUTES=0.2 bash train/device/train.sh --arch dim=64
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${OUT:?OUT: the folder whose files come back}"
episodes="${TRAIN_EPISODES:-100000}"
validation="${VALIDATION_EPISODES:-1024}"
minutes="${TRAIN_MINUTES:-7}"
jobs="${JOBS:-$(nproc)}"
device="${DEVICE:-cuda}"
work="${WORK:-/tmp/adpro-train}"
kit=.device-kit/adpro-task.tar.xz
python="${PYTHON:-python3}"
log="$out/train.log"
mkdir -p "$out/model" "$work"
exec > >(tee -a "$log") 2>&1
started=$(date +%s)
stamp() { echo "[$(( $(date +%s) - started )) s] $*"; }

[[ -f "$kit" ]] || { echo "train.sh: no $kit (run bash train/device/pack.sh here and carry .device-kit)" >&2; exit 1; }
if [[ "$device" == cuda* ]] && ! "$python" -c 'import sys, torch; sys.exit(0 if torch.cuda.is_available() else 1)'; then
  echo "train.sh: $python's torch sees no GPU (DEVICE=$device)" >&2; exit 1
fi
rm -rf "$work/bundle" "$work/train" "$work/validation" "$work"/part-*
# Python's tarfile where tar has no xz (its lzma module is part of CPython).
tar -xJf "$kit" -C "$work" 2>/dev/null ||
  "$python" -c 'import sys, tarfile; tarfile.open(sys.argv[1]).extractall(sys.argv[2])' "$kit" "$work"
loader="$work/bundle/lib/$(cat "$work/bundle/loader")"
task() { "$loader" --library-path "$work/bundle/lib" "$work/bundle/adpro-task" "$@"; }
stamp "adpro-task of $(cat .device-kit/commit 2>/dev/null || echo '?'); $("$python" -c 'import torch; print("torch", torch.__version__, "cuda", torch.cuda.is_available(), torch.cuda.get_device_name(0) if torch.cuda.is_available() else "")')"

# Even counts per generator: --copies mixed alternates 1 and 2 by the episode's index.
per=$(( ((episodes + jobs - 1) / jobs + 1) / 2 * 2 ))
pids=()
for (( j = 0; j * per < episodes; ++j )); do
  first=$(( j * per ))
  count=$(( episodes - first < per ? episodes - first : per ))
  task --split train --first "$first" --count "$count" --copies mixed --shard-size 8192 \
    --out "$work/part-$(printf %03d "$j")" --log-level warn &
  pids+=($!)
done
task --split validation --count "$validation" --copies mixed --out "$work/validation" --log-level warn
for pid in "${pids[@]}"; do wait "$pid"; done
mkdir -p "$work/train"
for part in "$work"/part-*; do
  for shard in "$part"/shard-*.safetensors; do
    mv "$shard" "$work/train/shard-$(basename "$part")-$(basename "$shard" .safetensors | cut -d- -f2).safetensors"
  done
done
stamp "generated $episodes train / $validation validation episodes ($(du -sh "$work/train" | cut -f1)) with $jobs generators"

PYTHONUNBUFFERED=1 "$python" train/train.py --train "$work/train" --validation "$work/validation" \
  --out "$out/model" --device "$device" --minutes "$minutes" --threads "$jobs" "$@"
# What comes back from $OUT: at most 8 files of 16 MiB each. A larger model comes back in
# parts (cat model.safetensors.part-* > model.safetensors); its curve can be drawn again from
# training_history.json.
weights="$out/model/model.safetensors"
if (( $(stat -c %s "$weights") > 16000000 )); then
  split -b 15000000 -a 1 "$weights" "$weights.part-"
  rm "$weights" "$out/model/training_curve.png"
  (( $(ls "$weights".part-* | wc -l) <= 4 )) || { echo "train.sh: the model is over 60 MB, more than comes back" >&2; exit 1; }
  stamp "model.safetensors split into $(ls "$weights".part-* | wc -l) parts"
fi
stamp "done"
