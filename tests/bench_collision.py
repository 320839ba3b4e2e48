"""Cost per call of CollisionAvoidance.compute_inequalities on the dual Panda (setter pairs)."""

import time

import numpy as np

from robots import load_dual_panda
from robots.collision import setter_collision_avoidance, setter_collision_model
from wbc import Configuration

r = load_dual_panda()
cm = setter_collision_model(r)
ca = setter_collision_avoidance(r, cm)
config = Configuration(r.model, r.q_home)
rng = np.random.default_rng(3)
binding, penetrating = [], []
while len(binding) < 20 or len(penetrating) < 20:
    q = rng.uniform(r.model.lowerPositionLimit + 0.05, r.model.upperPositionLimit - 0.05)
    config.update(q)
    C, d = ca.compute_inequalities(config, 0.01)
    if C.shape[0] >= 1:
        (
            binding
            if (np.array([p.distance for p in ca.pair_distances(config)]) > 0).all()
            else penetrating
        ).append(q)
binding, penetrating = binding[:20], penetrating[:20]


def cost(qs, reps=50):
    times, rows = [], []
    for _ in range(reps):
        for q in qs:
            config.update(q)
            t = time.perf_counter()
            C, _ = ca.compute_inequalities(config, 0.01)
            times.append(time.perf_counter() - t)
            rows.append(C.shape[0])
    return np.median(times) * 1e6, np.percentile(times, 90) * 1e6, np.mean(rows)


print("pairs", len(ca.pairs), "max_rows", ca.max_rows)
print(
    "home (no pair within d_i): median {:.0f} us, p90 {:.0f} us, rows {:.1f}".format(
        *cost([r.q_home] * 20)
    )
)
print(
    "binding, no penetration (random q): median {:.0f} us, p90 {:.0f} us, rows {:.1f}".format(
        *cost(binding)
    )
)
print(
    "binding, some pair penetrating (random q): median {:.0f} us, p90 {:.0f} us, rows {:.1f}".format(
        *cost(penetrating)
    )
)
config.update(r.q_home)
ca.compute_inequalities(config, 0.01)
t = time.perf_counter()
for _ in range(1000):
    ca.compute_inequalities(config, 0.01)
print(f"cached (same revision): {(time.perf_counter() - t) * 1e3:.1f} us")
