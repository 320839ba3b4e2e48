"""How far our Panda collision hulls are from the FR3's on the pairs the FR3's self-collision
avoidance checks: the figure behind :data:`robots.collision.FR3_GEOMETRY_ALLOWANCE`.

For uniform joint angles within both arms' limits, the distance of each pair
(:func:`robots.collision.fr3_self_pairs`, the left arm) on example-robot-data's Panda hulls less
the same pair's distance on the FR3's hulls (franky-sim's ``fr3.urdf``, whose
``linkN_coll.stl`` are the ``fr3.xml`` meshes franka-sim checks), over the samples where the
FR3's pair is within 0 to 150 mm::

    python -m bench.fr3_self_collision [--urdf .fci-venv/franky-sim/franky_sim/assets/fr3.urdf]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots import load_dual_panda
from robots.collision import fr3_self_pairs, setter_collision_model
from wbc.constraints import convex_geometry_model
from wbc.models import register_pairs

DEFAULT_URDF = Path(".fci-venv/franky-sim/franky_sim/assets/fr3.urdf")
NEAR = 0.15  # m: the FR3 pair distances that matter for the margin


def pair_distances(model, geometry_model, q: np.ndarray) -> np.ndarray:
    """Every registered pair's signed distance (m) at ``q``."""
    data, geometry_data = model.createData(), pin.GeometryData(geometry_model)
    pin.updateGeometryPlacements(model, data, geometry_model, geometry_data, q)
    pin.computeDistances(geometry_model, geometry_data)
    return np.array([result.min_distance for result in geometry_data.distanceResults])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--urdf", type=Path, default=DEFAULT_URDF)
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if not args.urdf.is_file():
        print(f"no FR3 URDF at {args.urdf} (make fci-sim installs it)", file=sys.stderr)
        return 2
    fr3 = pin.buildModelFromUrdf(str(args.urdf))
    fr3_hulls = convex_geometry_model(
        pin.buildGeomFromUrdf(
            fr3, str(args.urdf), pin.GeometryType.COLLISION, package_dirs=[str(args.urdf.parent)]
        )
    )
    robot = load_dual_panda()
    panda_hulls = setter_collision_model(robot)
    pairs = [p for p in fr3_self_pairs(panda_hulls) if p[0].startswith("left_")]
    register_pairs(panda_hulls, pairs)
    register_pairs(fr3_hulls, [(a.replace("left_panda_", "fr3_"), b.replace("left_panda_", "fr3_"))
                               for a, b in pairs])  # fmt: skip
    columns = [robot.model.joints[robot.model.getJointId(f"left_panda_joint{k}")].idx_q
               for k in range(1, 8)]  # fmt: skip
    low = np.maximum(fr3.lowerPositionLimit[:7], robot.model.lowerPositionLimit[columns]) + 0.05
    high = np.minimum(fr3.upperPositionLimit[:7], robot.model.upperPositionLimit[columns]) - 0.05
    rng = np.random.default_rng(args.seed)
    excess, fr3_distance = [], []
    for _ in range(args.samples):
        angles = rng.uniform(low, high)
        q_fr3, q_panda = np.zeros(fr3.nq), robot.q_home.copy()
        q_fr3[:7], q_panda[columns] = angles, angles
        theirs = pair_distances(fr3, fr3_hulls, q_fr3)
        excess.append(pair_distances(robot.model, panda_hulls, q_panda) - theirs)
        fr3_distance.append(theirs)
    excess_mm, near = 1e3 * np.array(excess), np.array(fr3_distance)
    near = (near >= 0.0) & (near < NEAR)
    for k, (a, b) in enumerate(pairs):
        if near[:, k].any():
            print(f"{a} / {b}: {near[:, k].sum():4d} samples, Panda - FR3 "
                  f"max {excess_mm[near[:, k], k].max():5.1f} mm, "
                  f"p99 {np.percentile(excess_mm[near[:, k], k], 99):5.1f} mm")  # fmt: skip
    print(f"all pairs: max {excess_mm[near].max():.1f} mm, "
          f"p99 {np.percentile(excess_mm[near], 99):.1f} mm")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
