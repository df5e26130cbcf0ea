"""Reference implementation of GMR (eq. 4), SDD (eq. 8), SPD (eq. 7) and the max-entropy
posterior with confidence (eq. 9, 10), written from the paper's equations with numpy and
nothing else of the project. It is deliberately the straightforward vectorised version a
researcher would write, so the Rust predictors can be checked against it and timed beside it.

Input (JSON on stdin or a file):
  {"model": <shared-intent model file object>, "goals": [[x,y,z], ...],
   "window": {"positions": [[...], ...], "velocities": [[...], ...]},
   "epsilon": 0.01, "spd": {"dt": .., "horizon": ..},
   "repeat": 1, "clock": "wall" | "cpu"}
Output (JSON on stdout): {"sdd": {"costs": [...], "posterior": [...], "confidence": c},
                          "spd": {...}, "seconds_per_step": {"sdd": s, "spd": s}}
"""

import json
import sys
import time

import numpy as np


class Gmr:
    """f̂(ξ) = Σ_k h_k(ξ) A^k ξ with h_k ∝ π_k N(ξ; μ_k, Σ_k), target at the origin."""

    def __init__(self, params: dict):
        d = params["dim"]
        comps = params["components"]
        self.dim = d
        self.priors = np.array([c["prior"] for c in comps])
        self.mu = np.array([c["mu_x"] for c in comps])  # K×d
        self.sigma = np.array([np.reshape(c["sigma_x"], (d, d)) for c in comps])  # K×d×d
        self.a = np.array([np.reshape(c["a"], (d, d)) for c in comps])  # K×d×d
        self.sigma_inv = np.linalg.inv(self.sigma)
        self.log_norm = np.log(self.priors) - 0.5 * np.log(np.linalg.det(self.sigma))

    def __call__(self, xi: np.ndarray) -> np.ndarray:
        """f̂ at each row of xi (n×d)."""
        diff = xi[:, None, :] - self.mu[None, :, :]  # n×K×d
        mahal = np.einsum("nki,kij,nkj->nk", diff, self.sigma_inv, diff)
        log_h = self.log_norm[None, :] - 0.5 * mahal
        log_h -= log_h.max(axis=1, keepdims=True)
        h = np.exp(log_h)
        h /= h.sum(axis=1, keepdims=True)
        ax = np.einsum("kij,nj->nki", self.a, xi)  # n×K×d
        return np.einsum("nk,nki->ni", h, ax)


def rollout(f: Gmr, start: np.ndarray, goal: np.ndarray, dt: float, tol: float, max_steps: int) -> np.ndarray:
    """Forward-Euler path from start to goal under f̂(ξ − G), start included."""
    pts = [start.copy()]
    x = start.copy()
    for _ in range(max_steps):
        if np.linalg.norm(x - goal) <= tol:
            break
        x = x + f((x - goal)[None, :])[0] * dt
        pts.append(x.copy())
    return np.array(pts)


def dtw(a: np.ndarray, b: np.ndarray) -> float:
    """Sum of Euclidean distances along the optimal warping path."""
    n, m = len(a), len(b)
    cost = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
    return float(acc[n, m])


def posterior(costs: np.ndarray, epsilon: float):
    """Eq. 9 with β = −ln ε / C_min, and the confidence of eq. 10."""
    c_min = costs.min()
    if c_min <= 0.0:
        # A perfect match: every goal with zero cost shares the mass.
        p = (costs <= 0.0).astype(float)
    else:
        beta = -np.log(epsilon) / c_min
        w = np.exp(-beta * (costs - c_min))
        p = w
    p = p / p.sum()
    top = np.sort(p)[::-1]
    return p, float(top[0] - (top[1] if len(top) > 1 else 0.0))


def sdd_costs(f: Gmr, goals: np.ndarray, positions: np.ndarray, velocities: np.ndarray, eps_speed: float = 1e-9):
    costs = np.empty(len(goals))
    for g, goal in enumerate(goals):
        pref = f(positions - goal)
        num = np.einsum("ni,ni->n", pref, velocities)
        den = np.linalg.norm(pref, axis=1) * np.linalg.norm(velocities, axis=1)
        # Where either velocity is (near) zero the direction is undefined: it carries no
        # evidence, scored as the neutral deviation 1 (cos = 0).
        cos = np.where(den > eps_speed, num / np.maximum(den, eps_speed), 0.0)
        costs[g] = np.abs(1.0 - cos).sum()
    return costs


def spd_costs(f: Gmr, goals: np.ndarray, positions: np.ndarray, dt: float, horizon: int):
    """Eq. 7: the window continued by the model's path from U_T (horizon steps) against the
    model's path from the window's first point, of the same length N + horizon."""
    n = len(positions)
    costs = np.empty(len(goals))
    for g, goal in enumerate(goals):
        continuation = rollout(f, positions[-1], goal, dt, 0.0, horizon)[1:]
        observed_then_planned = np.vstack([positions, continuation])
        preferred = rollout(f, positions[0], goal, dt, 0.0, n + horizon - 1)
        costs[g] = dtw(observed_then_planned, preferred)
    return costs


def main() -> None:
    src = open(sys.argv[1]) if len(sys.argv) > 1 else sys.stdin
    job = json.load(src)
    f = Gmr(job["model"]["params"])
    d = f.dim
    goals = np.array(job["goals"], dtype=float)[:, :d]
    positions = np.array(job["window"]["positions"], dtype=float)[:, :d]
    velocities = np.array(job["window"]["velocities"], dtype=float)[:, :d]
    eps = job.get("epsilon", 0.01)
    spd = job["spd"]
    repeat = max(1, int(job.get("repeat", 1)))
    # "cpu": process CPU time, immune to preemption on a shared machine (what the Rust side
    # of the speed benchmark measures); "wall": elapsed time.
    clock = time.process_time if job.get("clock") == "cpu" else time.perf_counter
    out = {"seconds_per_step": {}}
    for name, fn in (
        ("sdd", lambda: sdd_costs(f, goals, positions, velocities)),
        ("spd", lambda: spd_costs(f, goals, positions, spd["dt"], spd["horizon"])),
    ):
        t0 = clock()
        for _ in range(repeat):
            costs = fn()
        out["seconds_per_step"][name] = (clock() - t0) / repeat
        p, conf = posterior(costs, eps)
        out[name] = {"costs": costs.tolist(), "posterior": p.tolist(), "confidence": conf}
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
