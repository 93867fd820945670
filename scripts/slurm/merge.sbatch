#!/bin/bash
# Join a campaign's shards once the array is done (submit with --dependency=afterok:<array>).
#SBATCH --job-name=hitch-merge
#SBATCH --output=slurm-%j-merge.out
set -euo pipefail
out=${1:?usage: sbatch merge.sbatch OUT}
exec hitch campaign merge "$out"
