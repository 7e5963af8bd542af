#!/usr/bin/env python3
"""Straightforward PyTorch Off-GLADIUS (docs/DESIGN.md section 1), the speed reference for bench/.

One iteration: xi_steps ascent Adam steps on xi (D = mean (m V(s') - xi(s)[a])^2, Q frozen),
each on a fresh uniform batch, then one descent Adam step on Q with the full residual
gradient (L = mean [(r + g m V(s') - Q(s)[a])^2 - g^2 (m V(s') - xi(s)[a])^2], gradient
through both Q(s) and V(s'), xi frozen). Synthetic data of the paper's size (1M transitions)
lives on the GPU. Modes: eager, CUDA graph (torch.cuda.graph with capturable Adam) and
torch.compile. Prints one JSON object per (config, mode) with it/s, then a JSON list.
With --device cpu the same iteration runs eagerly on the CPU with --threads intra-op threads
(bench/cpu_vs_pytorch.sh runs it beside the gladius CPU backend).

    python3 bench/pytorch_reference.py [--iterations 200] [--modes eager,graph,compile]
    python3 bench/pytorch_reference.py --device cpu --threads 2 --modes eager --envs LunarLander-v3
"""
import argparse
import json
import time

import torch
import torch.nn as nn

CONFIGS = {
    # env: (obs_dim, actions, xi_steps, lr_q, lr_xi, lambda)
    "CartPole-v1": (4, 2, 5, 3e-4, 3e-3, 1.0),
    "Acrobot-v1": (6, 3, 5, 3e-4, 3e-4, 0.1),
    "LunarLander-v3": (8, 4, 10, 3e-4, 3e-3, 0.1),
}
GAMMA, BATCH, HIDDEN, DATASET = 0.99, 1024, (128, 128), 1_000_000


def mlp(inp, out):
    layers, width = [], inp
    for h in HIDDEN:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, out))
    net = nn.Sequential(*layers)
    for m in net:
        if isinstance(m, nn.Linear):
            nn.init.orthogonal_(m.weight, gain=2**0.5)
            nn.init.zeros_(m.bias)
    return net


def soft_value(q, lam):
    return lam * torch.logsumexp(q / lam, dim=-1)


class OffGladius:
    def __init__(self, env, device, capturable):
        obs_dim, self.actions, self.xi_steps, lr_q, lr_xi, self.lam = CONFIGS[env]
        g = torch.Generator(device="cpu").manual_seed(0)
        self.obs = torch.randn(DATASET, obs_dim, generator=g).to(device)
        self.next_obs = torch.randn(DATASET, obs_dim, generator=g).to(device)
        self.action = torch.randint(0, self.actions, (DATASET,), generator=g).to(device)
        self.reward = torch.randn(DATASET, generator=g).to(device)
        self.mask = (torch.rand(DATASET, generator=g) > 0.02).float().to(device)
        self.q = mlp(obs_dim, self.actions).to(device)
        self.xi = mlp(obs_dim, self.actions).to(device)
        self.opt_q = torch.optim.Adam(self.q.parameters(), lr=lr_q, capturable=capturable)
        self.opt_xi = torch.optim.Adam(self.xi.parameters(), lr=lr_xi, capturable=capturable)
        self.device = device

    def batch(self):
        i = torch.randint(0, DATASET, (BATCH,), device=self.device)
        return self.obs[i], self.action[i], self.reward[i], self.next_obs[i], self.mask[i]

    def ascent_step(self):
        s, a, _, s2, m = self.batch()
        with torch.no_grad():
            v_next = soft_value(self.q(s2), self.lam)
        xi_sa = self.xi(s).gather(1, a[:, None]).squeeze(1)
        loss = ((m * v_next - xi_sa) ** 2).mean()
        self.opt_xi.zero_grad(set_to_none=False)
        loss.backward()
        self.opt_xi.step()
        return loss.detach()

    def descent_step(self):
        s, a, r, s2, m = self.batch()
        q_all = self.q(torch.cat([s, s2]))
        q_sa = q_all[:BATCH].gather(1, a[:, None]).squeeze(1)
        v_next = soft_value(q_all[BATCH:], self.lam)  # gradient flows through V(s') too
        with torch.no_grad():
            xi_sa = self.xi(s).gather(1, a[:, None]).squeeze(1)
        delta = r + GAMMA * m * v_next - q_sa
        e = m * v_next - xi_sa
        loss = (delta**2 - GAMMA**2 * e**2).mean()
        self.opt_q.zero_grad(set_to_none=False)
        loss.backward()
        self.opt_q.step()
        return loss.detach()

    def iteration(self):
        for _ in range(self.xi_steps):
            self.ascent_step()
        return self.descent_step()


def time_iterations(step, iterations, device, warmup=20, max_seconds=0.0):
    if device.type == "cpu":
        # Fewer warm-up iterations, and a time cap: a CPU run beside other work can be slow.
        for _ in range(3):
            step()
        start = time.perf_counter()
        done = 0
        while done < iterations:
            step()
            done += 1
            if max_seconds > 0 and time.perf_counter() - start > max_seconds:
                break
        return done / (time.perf_counter() - start)
    for _ in range(warmup):
        step()
    torch.cuda.synchronize()
    start, stop = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
    start.record()
    for _ in range(iterations):
        step()
    stop.record()
    torch.cuda.synchronize()
    return iterations / (start.elapsed_time(stop) * 1e-3)


def run(env, mode, iterations, device, max_seconds=0.0):
    torch.manual_seed(0)
    algo = OffGladius(env, device, capturable=(mode == "graph"))
    if mode == "eager":
        step = algo.iteration
    elif mode == "compile":
        algo.ascent_step = torch.compile(algo.ascent_step)
        algo.descent_step = torch.compile(algo.descent_step)
        step = algo.iteration
    elif mode == "graph":
        # Warm up on a side stream (allocates grads and optimizer state), then capture.
        side = torch.cuda.Stream()
        side.wait_stream(torch.cuda.current_stream())
        with torch.cuda.stream(side):
            for _ in range(3):
                algo.iteration()
        torch.cuda.current_stream().wait_stream(side)
        graph = torch.cuda.CUDAGraph()
        with torch.cuda.graph(graph):
            algo.iteration()
        step = graph.replay
    else:
        raise ValueError(mode)
    its = time_iterations(step, iterations, device, max_seconds=max_seconds)
    return {
        "impl": "pytorch",
        "env": env,
        "mode": mode,
        "iterations_per_second": its,
        "batch": BATCH,
        "hidden": list(HIDDEN),
        "xi_steps": CONFIGS[env][2],
        "torch": torch.__version__,
        "device": torch.cuda.get_device_name() if device.type == "cuda" else "cpu",
        "threads": torch.get_num_threads(),
        "blas": blas_name() if device.type == "cpu" else "cublas",
    }


def blas_name():
    config = torch.__config__.show()
    for name in ("mkl", "openblas", "blis", "eigen"):
        if f"BLAS_INFO={name}" in config:
            return name
    return "unknown"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--modes", default="eager,graph,compile")
    parser.add_argument("--envs", default=",".join(CONFIGS))
    parser.add_argument("--device", default="cuda", choices=("cuda", "cpu"))
    parser.add_argument("--threads", type=int, default=0, help="CPU intra-op threads (0: torch's)")
    parser.add_argument("--max-seconds", type=float, default=0.0,
                        help="CPU: stop timing after this long (0: no limit)")
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    results = []
    for env in args.envs.split(","):
        for mode in args.modes.split(","):
            t0 = time.time()
            try:
                result = run(env, mode, args.iterations, device, args.max_seconds)
            except Exception as error:  # one broken mode must not hide the others
                result = {"impl": "pytorch", "env": env, "mode": mode, "error": repr(error)}
            result["wall_s"] = time.time() - t0
            print(json.dumps(result), flush=True)
            results.append(result)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
