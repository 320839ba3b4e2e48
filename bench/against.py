"""The 4-level tick of another commit, this working tree and pink, side by side in one process.

``python bench/against.py REF [--blocks N] [--motion | --collision]``

On a shared, noisy host the same code reads up to +-30% apart from one process to the next, so
a speed change can only be judged within one process. This script extracts ``wbc``, ``robots``,
``bench`` and ``examples`` at git ``REF`` into ``out/against/<sha>/`` as the packages ``wbc_ref``,
``robots_ref``, ``bench_ref`` and ``examples_ref`` (their absolute imports rewritten; numba compiles that copy once
and caches it there), builds the bench's dual-Panda 4-level tick from both copies and pink's
tick on the same targets, and lets the three take turns in blocks of 50 ticks. ``--motion``
gives both wbc controllers the Panda's acceleration and jerk limits at 1 kHz instead (bounds
binding on most ticks); pink keeps its own limits then, as a yardstick of the host.
``--collision`` runs the collision bench's single Panda with a binding collision row instead
(``bench/collision.py``'s ``b_binding``), with embodik's tick on the same scene as the
yardstick (the ``bench`` extra).

It prints the medians (us), the ratios and the ratio of the two wbc ticks in each fifth of the
run. Both copies must have ``bench/scenario.py`` with ``dual_panda_case`` and ``make_wbc``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import io
import re
import subprocess
import sys
import tarfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # ``python bench/against.py`` from the project root
    sys.path.insert(0, str(ROOT))

PACKAGES = ("wbc", "robots", "bench", "examples")
IMPORT = re.compile(
    r"^(\s*)(from|import)\s+(wbc|robots|bench|examples)\b(?!\.)(\s+as\b)?", re.MULTILINE
)
DOTTED = re.compile(r"^(\s*)(from)\s+(wbc|robots|bench|examples)\.", re.MULTILINE)
#: A dotted module path alone in a string literal (``wbc.arguments`` imports the classes it
#: checks by such names).
MODULE_STRING = re.compile(r"""(["'])(wbc|robots|bench|examples)((?:\.\w+)+)\1""")
BLOCK = 50


def rename_imports(source: str) -> str:
    """``source`` with its absolute imports of ``wbc``, ``robots``, ``bench`` and ``examples``
    renamed ``*_ref`` (relative imports and other names untouched); a plain ``import wbc``
    becomes ``import wbc_ref as wbc``, so the code's ``wbc.`` names still resolve. A string that
    is a dotted path into one of them (``"wbc.configuration"``, which ``wbc.arguments`` imports
    by name) is renamed too, so the copy checks its arguments against its own classes."""

    def renamed(match: re.Match[str]) -> str:
        indent, keyword, package, alias = match[1], match[2], match[3], match[4]
        if keyword == "import" and alias is None:
            return f"{indent}import {package}_ref as {package}"
        return f"{indent}{keyword} {package}_ref{alias or ''}"

    source = MODULE_STRING.sub(r"\1\2_ref\3\1", source)
    return DOTTED.sub(r"\1\2 \3_ref.", IMPORT.sub(renamed, source))


def extract(ref: str) -> Path:
    """``out/against/<sha>/`` holding ``REF``'s packages renamed ``<name>_ref``."""
    sha = subprocess.run(
        ["git", "rev-parse", "--verify", f"{ref}^{{commit}}"], cwd=ROOT, check=True,
        capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    folder = ROOT / "out" / "against" / sha
    if (folder / "wbc_ref" / "__init__.py").exists() and (folder / "examples_ref").exists():
        return folder
    archive = subprocess.run(
        ["git", "archive", "--format=tar", sha, *PACKAGES], cwd=ROOT, check=True,
        capture_output=True,
    ).stdout  # fmt: skip
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        for member in tar.getmembers():
            if not member.isfile():
                continue
            package, _, rest = member.name.partition("/")
            target = folder / f"{package}_ref" / rest
            target.parent.mkdir(parents=True, exist_ok=True)
            data = tar.extractfile(member)
            if data is None:
                continue
            content = data.read()
            if member.name.endswith(".py"):
                content = rename_imports(content.decode()).encode()
            target.write_bytes(content)
    return folder


def wbc_setup(prefix: str, motion: bool) -> tuple[Any, float]:
    """The bench's 4-level dual-Panda setup from the copy named ``prefix`` ("" or "_ref")."""
    scenario = importlib.import_module(f"bench{prefix}.scenario")
    setup = scenario.make_wbc(scenario.dual_panda_case(), "qp")
    if not motion:
        return setup, scenario.DT
    limits = importlib.import_module(f"robots{prefix}.panda_limits")
    controller = importlib.import_module(f"wbc{prefix}").Controller
    setup.controller = controller(
        setup.config, setup.tasks.stack(4), limits=[limits.panda_motion_limit(setup.config.model)]
    )
    return setup, 0.001


def tick_steps(motion: bool) -> dict[str, Callable[[], float]]:
    """The 4-level tick of both copies and pink's, each a timed step (pink's only when the
    ``bench`` extra is installed: the two copies' ratio needs no yardstick)."""
    ref, ref_dt = wbc_setup("_ref", motion)
    current, dt = wbc_setup("", motion)
    from bench.scenario import dual_panda_case, make_pink, timed_pink_tick, timed_wbc_tick

    steps: dict[str, Callable[[], float]] = {
        "ref": lambda: timed_wbc_tick(ref, ref_dt)[0],
        "current": lambda: timed_wbc_tick(current, dt)[0],
    }
    if importlib.util.find_spec("pink") is None:
        print("pink is not installed (the bench extra): ref against the working tree only")
        return steps
    pink = make_pink(dual_panda_case())
    steps["pink"] = lambda: timed_pink_tick(pink)
    return steps


def collision_steps(folder: Path) -> dict[str, Callable[[], float]]:
    """The collision bench's binding tick of both copies and embodik's (when installed)."""
    steps = {"ref": collision_step("_ref"), "current": collision_step("")}
    if importlib.util.find_spec("embodik") is None:
        print("embodik is not installed (the bench extra): ref against the working tree only")
        return steps
    steps["embodik"] = embodik_step(folder)
    return steps


def collision_step(prefix: str) -> Callable[[], float]:
    """One timed tick of the collision bench's binding scenario from the copy ``prefix``."""
    collision = importlib.import_module(f"bench{prefix}.collision")
    model, geometry, _ = importlib.import_module(f"examples{prefix}.panda_avoid").build()
    return collision.make_wbc("b_binding", model, geometry).step


def embodik_step(folder: Path) -> Callable[[], float]:
    """One timed tick of embodik on the collision bench's binding scenario."""
    from bench.collision import embodik_urdf, make_embodik

    return make_embodik("b_binding", embodik_urdf(folder)).step


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python bench/against.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )  # fmt: skip
    parser.add_argument("ref", help="the git commit (or branch, tag) to compare with")
    parser.add_argument("--blocks", type=int, default=60, help="blocks of 50 ticks per method")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--motion", action="store_true", help="Panda motion limits at 1 kHz")
    mode.add_argument(
        "--collision", action="store_true", help="the single Panda with a binding collision row"
    )
    args = parser.parse_args(argv)
    if args.blocks < 5:
        parser.error(f"--blocks must be at least 5 (the first 4 are warm-up), got {args.blocks}")
    try:
        folder = extract(args.ref)
    except subprocess.CalledProcessError as error:
        parser.error(f"cannot read {args.ref!r} from git: {error.stderr.strip()}")
    sys.path.insert(0, str(folder))
    try:
        steps = collision_steps(folder) if args.collision else tick_steps(args.motion)
    except (ImportError, AttributeError) as error:
        parser.error(f"{args.ref} has no bench scenario this script can run: {error}")
    yardstick = "embodik" if args.collision else "pink"
    times: dict[str, list[float]] = {name: [] for name in steps}
    for block in range(args.blocks):
        for name, step in steps.items():
            for _ in range(BLOCK):
                elapsed = step()
                if block >= 4:  # warm-up (and numba's first compilation of the copy)
                    times[name].append(elapsed)
    medians = {name: float(np.median(values)) * 1e6 for name, values in times.items()}
    scene = ", Panda motion limits at 1 kHz" if args.motion else ""
    scene = ", collision row binding" if args.collision else scene
    print(f"{args.ref} ({folder.name[:10]}) against the working tree{scene}")
    for name, value in medians.items():
        p95 = float(np.percentile(times[name], 95)) * 1e6
        print(f"  {name:8s} median {value:8.1f} us   p95 {p95:8.1f} us")
    if yardstick in medians:
        print(f"  ref / {yardstick} {medians['ref'] / medians[yardstick]:.3f}   current / "
              f"{yardstick} {medians['current'] / medians[yardstick]:.3f}")  # fmt: skip
    print(f"  current / ref {medians['current'] / medians['ref']:.3f}")
    fifths = [
        float(np.median(c) / np.median(r))
        for c, r in zip(
            np.array_split(times["current"], 5), np.array_split(times["ref"], 5), strict=True
        )
    ]
    print("  current / ref in each fifth: " + ", ".join(f"{f:.3f}" for f in fifths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
