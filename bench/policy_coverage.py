#!/usr/bin/env python3
"""Where a trained greedy policy goes, measured against the dataset it was trained on.

Runs the greedy policy of one replica of a checkpoint in the environment and reports, per
episode and on average, what offline RL fails by when it fails by extrapolation:

    coverage   distance from each visited state to its nearest dataset state, after
               standardising every observation dimension by the dataset's own spread
               (dist_median, dist_p90; far_share = share of visited states farther than
               --far, default 1 standard deviation in that joint metric)
    value      Q(s_t, a_t) along the trajectory against the discounted return the episode then
               earned from s_t (overestimate = their mean difference; positive means Q
               promised more than it delivered), and the same at the first state
    behaviour  return, length, whether it terminated, the greedy action histogram

    python3 bench/policy_coverage.py --checkpoint RUN_DIR_OR_FILE --dataset DATA_DIR \
        --env LunarLander-v3 [--replica 0] [--episodes 20] [--seed 5000] [--gamma 0.99] \
        [--reference-rows 60000] [--per-episode]

Needs numpy, h5py and the gladius Python package (pip install .), whose Q network and
environments are the trainer's own.
"""
import argparse
import json
import sys

import h5py
import numpy as np

from q_against_returns import main_data_file

try:
    import gladius
except ImportError:
    sys.exit("the gladius Python package is not importable: pip install . from the repository")


def reference_states(data_file, rows, seed):
    """A uniform sample of the dataset's states and the observations' mean and spread."""
    with h5py.File(data_file, "r") as f:
        obs = np.concatenate([f[k]["observations"][:-1] for k in sorted(f.keys())])
    mean, std = obs.mean(axis=0), obs.std(axis=0)
    std[std == 0] = 1.0  # a constant dimension (e.g. a leg contact never set) adds no distance
    pick = np.random.default_rng(seed).choice(len(obs), size=min(rows, len(obs)), replace=False)
    return ((obs[pick] - mean) / std).astype(np.float32), mean, std


def nearest_distance(states, reference, mean, std, chunk=2048):
    """Euclidean distance of each standardised state to its nearest reference state."""
    ref_sq = (reference * reference).sum(axis=1)
    out = np.empty(len(states))
    for i in range(0, len(states), chunk):
        x = ((states[i:i + chunk] - mean) / std).astype(np.float32)
        d2 = (x * x).sum(axis=1)[:, None] + ref_sq[None, :] - 2.0 * x @ reference.T
        out[i:i + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


def rollout(model, env, replica, seed, gamma):
    """One greedy episode: visited states, Q at the taken actions, rewards, actions."""
    obs, _ = env.reset(seed=seed)
    states, q_taken, rewards, actions = [], [], [], []
    terminated = truncated = False
    while not (terminated or truncated):
        q = np.asarray(model.q(np.asarray(obs, np.float32)[None], replica=replica))[0]
        a = int(q.argmax())
        states.append(obs)
        q_taken.append(q[a])
        actions.append(a)
        obs, r, terminated, truncated, _ = env.step(a)
        rewards.append(r)
    to_go = np.zeros(len(rewards))
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = rewards[t] + gamma * acc
        to_go[t] = acc
    return np.array(states), np.array(q_taken), np.array(rewards), np.array(actions), to_go, \
        bool(terminated)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", required=True, help="checkpoint file or run folder")
    p.add_argument("--dataset", required=True, help="Minari dataset folder (holds data/)")
    p.add_argument("--env", required=True, help="environment id, e.g. LunarLander-v3")
    p.add_argument("--replica", type=int, default=0)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=5000, help="episode i starts from reset(seed + i)")
    p.add_argument("--gamma", type=float, default=0.99, help="the run's discount factor")
    p.add_argument("--far", type=float, default=1.0, help="distance counted as far from the data")
    p.add_argument("--reference-rows", type=int, default=60000,
                   help="dataset states the distances are taken to (a uniform sample)")
    p.add_argument("--per-episode", action="store_true", help="also print one line per episode")
    args = p.parse_args()
    if args.episodes < 1 or args.reference_rows < 1:
        sys.exit("--episodes and --reference-rows must be at least 1")

    reference, mean, std = reference_states(main_data_file(args.dataset), args.reference_rows, 0)
    model = gladius.load(args.checkpoint)
    if not 0 <= args.replica < model.replicas:
        sys.exit(f"--replica {args.replica}: the checkpoint holds replicas 0..{model.replicas - 1}")
    env = gladius.make_env(args.env)
    episodes = []
    for i in range(args.episodes):
        states, q_taken, rewards, actions, to_go, terminated = rollout(
            model, env, args.replica, args.seed + i, args.gamma)
        dist = nearest_distance(states, reference, mean, std)
        episode = {
            "seed": args.seed + i,
            "return": float(rewards.sum()),
            "length": int(len(rewards)),
            "terminated": terminated,
            "q_first": float(q_taken[0]),
            "return_first": float(to_go[0]),
            "overestimate": float((q_taken - to_go).mean()),
            "dist_median": float(np.median(dist)),
            "dist_p90": float(np.quantile(dist, 0.9)),
            "far_share": float((dist > args.far).mean()),
            "actions": (np.bincount(actions, minlength=model.num_actions) / len(actions)).tolist(),
        }
        episodes.append(episode)
        if args.per_episode:
            print(json.dumps(episode))
    summary = {"checkpoint": args.checkpoint, "replica": args.replica,
               "iteration": model.iteration, "episodes": len(episodes)}
    for key in ("return", "length", "terminated", "q_first", "return_first", "overestimate",
                "dist_median", "dist_p90", "far_share"):
        summary[key] = float(np.mean([e[key] for e in episodes]))
    summary["return_std"] = float(np.std([e["return"] for e in episodes]))
    summary["actions"] = np.round(np.mean([e["actions"] for e in episodes], axis=0), 3).tolist()
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
