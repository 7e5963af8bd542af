#!/usr/bin/env bash
# The reproduction's sweep (docs/REPRODUCTION.md): on the paper's datasets, grids of Off-GLADIUS
# settings trained as replicas of one run per grid, several grids side by side on one GPU, every
# replica's greedy policy evaluated every EVAL_EVERY iterations. Writes OUT/sweep.tgz (every
# metrics.csv and log) on exit, also after a timeout, and OUT/sweep_summary.md.
#
#   bench/stabiliser_sweep.sh GLADIUS_BINARY OUT_DIR [TIME_LIMIT_S=420]
#
# TIME_LIMIT_S bounds the whole script, the datasets included: the grids train until then.
# Environment: DATA (a folder where bench/paper_runs.sh PHASE=data already wrote <env>/data;
# default: build the datasets into OUT_DIR first), GRIDS (the grid names below to run,
# space-separated; default the first three), EVAL_EVERY (1000), EVAL_EPISODES (5), BACKEND (cuda).
set -uo pipefail
gladius=$(realpath "$1")
out=$(realpath -m "$2")
deadline=$(($(date +%s) + ${3:-420}))
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
work=/tmp/gladius-sweep
rm -rf "$work" && mkdir -p "$work"
archive() {
  (cd "$work" && tar czf "$out/sweep.tgz" --exclude='*/data' --exclude='*.gppo' . 2>/dev/null)
}
trap archive EXIT
trap 'exit 143' TERM INT

data=${DATA:-}
if [ -z "$data" ]; then
  data=$work/data
  ENVS="Acrobot-v1 LunarLander-v3" PHASE=data bash "$here/paper_runs.sh" "$gladius" "$data" \
    >"$work/data.log" 2>&1
  tail -2 "$work/data.log"
fi

# name env flags: one trainer each, its list flags forming the replica grid.
# acro follows docs/REPRODUCTION.md §2.5: from the reward level, whether a diminishing step size
# keeps the early peak to the run's end, and whether acting with the iterate average (which
# trains nothing differently: its replicas train as their twins without it) steadies the
# evaluations, on 5 seeds. ll follows §2.6: at the paper's lr_q the TD term stalls by 30k, a
# decay of 1e-3 freezes it by 9k, 1e-3 leads early and 3e-3 diverges, so the grid is over lr_q,
# a ten times later decay and the iterate average. acro-xi is the earlier grid over the bias
# correction and xi's step. ll-b1024/2048/4096 ask whether a larger batch, which lowers the
# noise of the descent step that §2.6 found to limit LunarLander, helps the stable preset (the
# batch is one per run, so each is its own run). ll-beta and ll-beta-b4096 follow §2.7, where
# half the bias correction reached the best single evaluations and did not keep them: whether
# the iterate average or a larger batch holds such a policy to the run's end. ll-avg and acro-avg
# put the iterate average of §2.7 (window 2500, which on two seeds raised the mid-run policies of
# three quarters of the correction by 75 and 114 on average) against the last iterate on 5 seeds
# of both environments, at full and three quarters of the correction. ll-cap and acro-cap
# follow §2.13, where the LunarLander seeds that collapsed on the device were those whose share
# of rows with a negative loss, and Q's level with it, kept rising: the correction capped at half
# and at all of each row's TD term, against no cap, on 5 seeds each.
grids=(
  "acro Acrobot-v1 --init-bias auto --lr-decay 0,1e-3 --average-q 0,1 --seeds 5"
  "acro-xi Acrobot-v1 --init-bias auto --debias-weight 0,1 --lr-decay 0,1e-3,3e-3 --lr-xi 3e-4,3e-3 --seeds 3"
  "ll LunarLander-v3 --init-bias auto --lr-q 3e-4,1e-3 --lr-decay 0,1e-4 --average-q 0,1 --seeds 3"
  "acro-init Acrobot-v1 --debias-weight 0,0.5,1 --init-bias 0,auto --lr-xi 3e-4,3e-3 --seeds 3"
  "ll-huber LunarLander-v3 --debias-weight 0,1 --init-bias 0,auto --huber 0,1 --seeds 3"
  "acro-opt Acrobot-v1 --debias-weight 0,1 --grad-clip 0,1 --lr-decay 0,1e-4 --seeds 3"
  "acro-shape Acrobot-v1 --debias-weight 1 --abs-residual 0,1 --huber 0,1 --seeds 3"
  "ll-xi LunarLander-v3 --debias-weight 1 --xi-steps 20 --lr-xi 3e-3,1e-2 --grad-clip 0,1 --seeds 3"
  "ll-b1024 LunarLander-v3 --preset stable --seeds 3"
  "ll-b2048 LunarLander-v3 --preset stable --batch 2048 --seeds 3"
  "ll-b4096 LunarLander-v3 --preset stable --batch 4096 --seeds 3"
  "ll-beta LunarLander-v3 --preset stable --debias-weight 0.5,1 --average-q 0,1 --seeds 3"
  "ll-beta-b4096 LunarLander-v3 --preset stable --batch 4096 --debias-weight 0.5,0.75,1 --seeds 3"
  "ll-avg LunarLander-v3 --preset stable --debias-weight 0.75,1 --average-q 0,1 --average-window 2500 --seeds 5"
  "acro-avg Acrobot-v1 --preset stable --debias-weight 0.75,1 --average-q 0,1 --average-window 2500 --seeds 5"
  "ll-cap LunarLander-v3 --preset stable --debias-cap 0,0.5,1 --seeds 5"
  "acro-cap Acrobot-v1 --preset stable --debias-cap 0,0.5,1 --seeds 5"
)
# Without MPS the processes take turns on the GPU, so their GPU times add up: acro (20
# replicas, ~70 s on an H100) and ll (24, ~240 s) fit one call; name the others in GRIDS.
default_grids="acro ll"
start=$(date +%s)
limit=$((deadline - start))
echo "training the grids for at most $limit s"
for g in "${grids[@]}"; do
  read -r name env flags <<<"$g"
  if [[ " ${GRIDS:-$default_grids} " != *" $name "* ]]; then continue; fi
  # shellcheck disable=SC2086
  timeout "$limit" "$gladius" train --dataset "$data/$env/data" --env "$env" --backend "${BACKEND:-cuda}" \
    --eval-every "${EVAL_EVERY:-1000}" --eval-episodes "${EVAL_EPISODES:-5}" \
    --log-every "${EVAL_EVERY:-1000}" $flags --out "$work/$name" --force \
    >"$work/$name.log" 2>&1 &
done
wait
echo "sweep training done in $(($(date +%s) - start)) s"
cp "$data"/*/collect.log "$work/" 2>/dev/null
for env in Acrobot-v1 LunarLander-v3; do
  [ -f "$data/$env/collect.log" ] && cp "$data/$env/collect.log" "$work/$env-collect.log"
done
python3 "$here/sweep_summary.py" "$work" | tee "$out/sweep_summary.md"
