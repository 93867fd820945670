#!/bin/bash
# A hitch campaign as a Slurm job array: each task flies its shard.
#   jobid=$(sbatch --parsable scripts/slurm/campaign.sbatch CAMPAIGN OUT)
#   sbatch --dependency=afterok:${jobid} scripts/slurm/merge.sbatch OUT
# Change --array to 0-(N-1) for N shards. A task that failed or was cancelled is flown again,
# alone, with `sbatch --array=<its id> scripts/slurm/campaign.sbatch CAMPAIGN OUT <N>`: it
# resumes its shard (its finished rows are kept) and `merge` then joins all N.
#SBATCH --job-name=hitch-campaign
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
campaign=${1:?usage: sbatch campaign.sbatch CAMPAIGN OUT [SHARDS]}
out=${2:?usage: sbatch campaign.sbatch CAMPAIGN OUT [SHARDS]}
# The whole array's size when only some of its tasks were re-submitted.
shard=slurm${3:+/$3}
exec hitch campaign "$campaign" --out "$out" --shard "$shard"
