#!/usr/bin/env bash
# The paper's comparison on every environment: a PPO behaviour policy, the paper's mixed
# 1M-transition dataset (gladius collect), then Off-GLADIUS, CQL and OptiDICE with their paper
# settings, 5 seeds trained at once as replicas, each replica's greedy policy evaluated every
# 1000 iterations over 10 episodes. Writes OUT/summary.md: per environment and algorithm, the
# final evaluation return (mean +- std over the 5 seeds), the iterations and the wall time.
#
#   bench/paper_runs.sh GLADIUS_BINARY OUT_DIR [BACKEND=cuda] [TIME_LIMIT_S=400]
#
# TIME_LIMIT_S bounds the whole training phase.
#
# The datasets are built side by side (CPU only). Training takes one environment at a time, its
# three algorithms side by side on the device (the wall times are those of 3 concurrent runs,
# not of one run alone). A run still going at its environment's share of TIME_LIMIT_S is
# stopped and reported with the iterations it reached.
# Environment: ITERS (iterations, default the paper's per environment), EVAL_EVERY (default
# 1000), TRANSITIONS (behaviour-policy transitions; default the paper's 700k, plus 300k random),
# PHASE (data: only the policies and datasets, which need no GPU; train: only the training, on
# datasets an earlier data phase wrote into OUT_DIR; default both), ENVS (space-separated
# environments, default all three).
set -uo pipefail
gladius=$1
out=$2
backend=${3:-cuda}
limit=${4:-400}
mkdir -p "$out"
read -r -a envs <<<"${ENVS:-CartPole-v1 Acrobot-v1 LunarLander-v3}"
algos=(off-gladius cql optidice)

phase=${PHASE:-all}

make_data() {
  local env=$1 dir=$out/$1
  mkdir -p "$dir"
  "$gladius" ppo --env "$env" --out "$dir/ppo.gppo" --quiet >"$dir/ppo.log" 2>&1 || return 1
  "$gladius" collect --env "$env" --behavior "ppo:$dir/ppo.gppo" --out "$dir/data" --force \
    ${TRANSITIONS:+--transitions $TRANSITIONS --random-transitions $((TRANSITIONS * 3 / 7))} \
    >"$dir/collect.log" 2>&1
}

train_env() {
  local env=$1 dir=$out/$1 env_limit=$2
  for algo in "${algos[@]}"; do
    timeout "$env_limit" "$gladius" train --algo "$algo" --dataset "$dir/data" --env "$env" \
      --backend "$backend" --seeds 5 --eval-every "${EVAL_EVERY:-1000}" --eval-episodes 10 \
      --log-every "${EVAL_EVERY:-1000}" ${ITERS:+--iters $ITERS} \
      --out "$dir/$algo" --force >"$dir/$algo.log" 2>&1 &
  done
  wait
}

start=$(date +%s)
if [ "$phase" != train ]; then
  for env in "${envs[@]}"; do make_data "$env" & done  # CPU only: side by side
  wait
  echo "datasets done in $(($(date +%s) - start)) s"
fi
[ "$phase" = data ] && exit 0
# One environment's three runs at a time; each environment gets an equal share of what is left
# of the time limit.
deadline=$(($(date +%s) + limit))
remaining_envs=${#envs[@]}
for env in "${envs[@]}"; do
  train_env "$env" $(((deadline - $(date +%s)) / remaining_envs))
  remaining_envs=$((remaining_envs - 1))
done
echo "training done in $(($(date +%s) - start)) s"

python3 - "$out" "${envs[@]}" <<'PY'
import csv, math, os, sys
out, envs = sys.argv[1], sys.argv[2:]
lines = ["| env | dataset mean return | algorithm | iterations | final eval return (5 seeds) | "
         "best eval (mean over seeds) | wall s |", "|---|---|---|---|---|---|---|"]
for env in envs:
    collect = os.path.join(out, env, "collect.log")
    data_return = "?"
    if os.path.exists(collect):
        text = open(collect).read()
        if "mean episode return" in text:
            data_return = text.split("mean episode return")[1].split()[0].strip(",")
    for algo in ("off-gladius", "cql", "optidice"):
        path = os.path.join(out, env, algo, "metrics.csv")
        if not os.path.exists(path):
            lines.append(f"| {env} | {data_return} | {algo} | - | not run | - | - |")
            continue
        rows = [r for r in csv.DictReader(open(path)) if r["eval_return"] != ""]
        if not rows:
            lines.append(f"| {env} | {data_return} | {algo} | - | no evaluation | - | - |")
            continue
        by_it = {}
        for r in rows:
            by_it.setdefault(int(r["iteration"]), []).append(float(r["eval_return"]))
        last = max(by_it)
        finals = by_it[last]
        mean = sum(finals) / len(finals)
        std = math.sqrt(sum((x - mean) ** 2 for x in finals) / len(finals))
        best = max(sum(v) / len(v) for v in by_it.values())
        wall = max(float(r["elapsed_s"]) for r in rows if int(r["iteration"]) == last)
        lines.append(f"| {env} | {data_return} | {algo} | {last} | {mean:.1f} ± {std:.1f} "
                     f"(n={len(finals)}) | {best:.1f} | {wall:.0f} |")
text = "\n".join(lines) + "\n"
open(os.path.join(out, "summary.md"), "w").write(text)
print(text)
PY
