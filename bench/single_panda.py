"""wbc against embodik on the single Panda, both of issue 37's scenes in one process
(``python bench/single_panda.py [--blocks N]``).

* **circle**: the collision bench's scene with its pairs never binding (``bench/collision.py``'s
  ``a_not_binding``: the hand's target on a 10 cm circle far from the sphere, collision avoidance
  the top level, dt 2 ms), wbc's tick and embodik's on the same pairs;
* **out of reach**: the bounded bench's scenario 1 (``bench/bounded.py``: position > orientation >
  posture toward a target 2 m away, the velocity limits saturating, dt 2 ms).

The four closed loops take turns in blocks of 50 ticks (each timed tick: the configuration's
update and the solve); the first 4 blocks are warm-up. Printed: medians and p95 (us), wbc /
embodik per scene, and that ratio in each fifth of the run (its spread on a shared machine).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:  # ``python bench/single_panda.py`` from the project root
    sys.path.insert(0, str(HERE.parent))

from bench.bounded_cases import make_embodik_panda, make_single_panda  # noqa: E402
from bench.collision import embodik_urdf, make_embodik, make_wbc  # noqa: E402
from examples.panda_avoid import build  # noqa: E402

BLOCK = 50
WARM_BLOCKS = 4
DT = 0.002
SCENES = ("circle", "out_of_reach")


def out_of_reach_steps() -> dict[str, Callable[[], float]]:
    """The bounded bench's scenario 1, wbc's and embodik's timed ticks."""
    wbc = make_single_panda(DT)
    embodik = make_embodik_panda(DT)

    def wbc_step() -> float:
        start = time.perf_counter()
        wbc.config.update(wbc.q)
        result = wbc.controller.compute_velocity(wbc.config, DT)
        elapsed = time.perf_counter() - start
        wbc.q = wbc.config.integrate(result.q_dot, DT)
        return elapsed

    def embodik_step() -> float:
        start = time.perf_counter()
        velocity = embodik.command()
        elapsed = time.perf_counter() - start
        embodik.advance(velocity)
        return elapsed

    return {"wbc": wbc_step, "embodik": embodik_step}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python bench/single_panda.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )  # fmt: skip
    parser.add_argument("--blocks", type=int, default=60, help="blocks of 50 ticks per method")
    args = parser.parse_args(argv)
    if args.blocks <= WARM_BLOCKS:
        parser.error(f"--blocks must be above {WARM_BLOCKS} (the warm-up), got {args.blocks}")
    model, geometry, _ = build()
    with tempfile.TemporaryDirectory() as folder:
        urdf = embodik_urdf(Path(folder))
        circle = {
            "wbc": make_wbc("a_not_binding", model, geometry).step,
            "embodik": make_embodik("a_not_binding", urdf).step,
        }
        steps = {"circle": circle, "out_of_reach": out_of_reach_steps()}
        times = {(scene, name): [] for scene in SCENES for name in ("wbc", "embodik")}
        for block in range(args.blocks):
            for scene in SCENES:
                for name, step in steps[scene].items():
                    for _ in range(BLOCK):
                        elapsed = step()
                        if block >= WARM_BLOCKS:
                            times[scene, name].append(elapsed)
    print(f"single Panda, wbc against embodik, {args.blocks - WARM_BLOCKS} blocks of {BLOCK}")
    for scene in SCENES:
        wbc, embodik = np.array(times[scene, "wbc"]), np.array(times[scene, "embodik"])
        for name, values in (("wbc", wbc), ("embodik", embodik)):
            print(f"  {scene:12s} {name:8s} median {np.median(values) * 1e6:8.1f} us   "
                  f"p95 {np.percentile(values, 95) * 1e6:8.1f} us")  # fmt: skip
        fifths = [
            float(np.median(w) / np.median(e))
            for w, e in zip(np.array_split(wbc, 5), np.array_split(embodik, 5), strict=True)
        ]
        print(f"  {scene:12s} wbc / embodik {np.median(wbc) / np.median(embodik):.3f}   "
              "in each fifth: " + ", ".join(f"{f:.3f}" for f in fifths))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
