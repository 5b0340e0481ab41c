#!/usr/bin/env bash
# Run a sweep's missing runs on the code of one commit, JOBS at a time; results land in this checkout.
#
#   eval/run_pinned.sh COMMIT CONFIG [FILTER] [JOBS]
#   eval/run_pinned.sh 0336eb0 configs/paper_mujoco.json 'hopper_noisy_velocity (vanilla_bc|primenet)' 2
#
# The runs execute in a git worktree of COMMIT (made once under $PINNED_ROOT), so a run keeps the code it
# started with while this checkout moves on, and each run records that commit. FILTER is an extended regex
# on "BENCHMARK METHOD SEED"; runs go in the order the sweep lists them. Every run is resumable: run the
# same command again after an interruption. CPUS=0 (a taskset list) keeps the runs on those cores, so a
# job sharing the machine (an expert's training) does not slow them unevenly.
set -euo pipefail
commit=$1
config=$2
filter=${3:-.}
jobs=${4:-2}
repo=$(git rev-parse --show-toplevel)
python=${PYTHON:-$repo/.venv/bin/python}
src=${PINNED_ROOT:-$HOME/.cache/lerobot_primenet/pinned}/$(git -C "$repo" rev-parse --short "$commit")
if [ ! -d "$src" ]; then
  mkdir -p "$(dirname "$src")"
  git -C "$repo" worktree add --detach "$src" "$commit"
fi
out=$repo/$("$python" -c 'import json, sys; print(json.load(open(sys.argv[1]))["out"])' "$src/$config")
# The runs read `compare_with`'s results (an equal-compute budget's reference runs) from COMMIT's copy
"$python" "$repo/eval/check_pinned_reference.py" "$src" "$repo" "$config"
cd "$src"
# no Flax in diffusers (it imports JAX and Flax wherever installed; no run uses them): seconds per start-up
export USE_FLAX=${USE_FLAX:-0}
# the runs themselves (xargs' children) carry the affinity; the listing step needs none
pin=()
if [ -n "${CPUS:-}" ]; then
  pin=(taskset -c "$CPUS")
fi
# commits before the sweep's draccus command line took a positional config and --print-commands
if grep -q "class SweepArgs" lerobot_primenet/bench/sweep.py; then
  list=(--config="$config" --out="$out" --print_commands=true)
else
  list=("$config" --out "$out" --print-commands)
fi
# a run's last three words are its benchmark, method and seed (bare, or as --benchmark= --method= --seed=)
"$python" -m lerobot_primenet.bench.sweep "${list[@]}" \
  | awk -v re="$filter" '{ run = $(NF-2) " " $(NF-1) " " $NF; gsub(/--(benchmark|method|seed)=/, "", run); if (run ~ re) print }' \
  | "${pin[@]}" xargs -P "$jobs" -I{} sh -c '{} > /dev/null 2>&1 || echo "failed: {}"'
