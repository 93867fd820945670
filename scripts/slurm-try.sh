#!/usr/bin/env bash
# The cluster recipe run for real on a local single-node Slurm (scripts/slurm-local.sh; root):
# a shipped campaign as a 4-task array with the merge as a dependent job, compared byte for
# byte with the same campaign flown unsharded; then one task cancelled mid-run, re-submitted
# alone, merged, and compared again. Uses scripts/slurm/*.sbatch as they are.
#   scripts/slurm-try.sh [CAMPAIGN]      (default tether_patrol: 1000 runs)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
campaign=${1:-tether_patrol}
cargo build --quiet --manifest-path "$repo/Cargo.toml" -p hitch-cli --bin hitch
export PATH="$repo/target/debug:$PATH"
"$repo/scripts/slurm-local.sh" up >/dev/null
work=$(mktemp -d /tmp/hitch-slurm-XXXXXX)
cd "$work"
echo "== in $work, campaign $campaign, hitch $(command -v hitch)"
wait_for() { # job ids: until none is pending or running
  while squeue -h -j "$1" 2>/dev/null | grep -q .; do sleep 1; done
}
hitch campaign "$campaign" --out whole > whole.log 2>&1
echo "unsharded: $(($(wc -l < whole/runs.csv) - 1)) rows"

echo "== the array and its merge"
array=$(sbatch --parsable "$repo/scripts/slurm/campaign.sbatch" "$campaign" sharded)
merge=$(sbatch --parsable --dependency=afterok:"$array" "$repo/scripts/slurm/merge.sbatch" sharded)
echo "array job $array, merge job $merge"
wait_for "$array,$merge"
cmp sharded/runs.csv whole/runs.csv && echo "sharded runs.csv is byte for byte the unsharded one"

echo "== one task cancelled mid-run, re-submitted alone"
array=$(sbatch --parsable "$repo/scripts/slurm/campaign.sbatch" "$campaign" cancelled)
merge=$(sbatch --parsable --dependency=afterok:"$array" "$repo/scripts/slurm/merge.sbatch" cancelled)
rows=cancelled/runs-shard-2-of-4.csv
until [ -f "$rows" ] && [ "$(wc -l < "$rows")" -gt 20 ]; do sleep 0.2; done
scancel "${array}_2"
echo "cancelled task ${array}_2 at $(($(wc -l < "$rows") - 1)) rows"
wait_for "$array"
# The merge waits on a task that did not end well: it can never run.
squeue -h -j "$merge" -o "merge job $merge: %T (%r)" || true
scancel "$merge"
hitch campaign merge cancelled > refused.log 2>&1 && { echo "a merge with a cancelled shard passed"; exit 1; }
echo "merge refused: $(grep -o 'shards [0-9, -]* of 4 did not finish' refused.log || tail -n 1 refused.log)"
again=$(sbatch --parsable --array=2 "$repo/scripts/slurm/campaign.sbatch" "$campaign" cancelled 4)
merge=$(sbatch --parsable --dependency=afterok:"$again" "$repo/scripts/slurm/merge.sbatch" cancelled)
echo "re-submitted as job $again, merge job $merge"
wait_for "$again,$merge"
grep -h "resumed" slurm-"${again}"_2.out || true
cmp cancelled/runs.csv whole/runs.csv && echo "after the re-submission runs.csv is byte for byte the unsharded one"
grep -h '"complete"' cancelled/campaign.json
