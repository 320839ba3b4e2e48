"""pyproject.toml and the wheel: the license as an SPDX expression, the core dependencies the
library imports (the demo's behind extras), and a wheel that runs a Panda loop in a fresh venv
with nothing but them."""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
import zipfile
from pathlib import Path

import pytest

PYPROJECT = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())


def test_license_is_an_spdx_string():
    assert PYPROJECT["project"]["license"] == "BSD-3-Clause"


def test_build_needs_a_setuptools_that_reads_spdx_licenses():
    requires = PYPROJECT["build-system"]["requires"]
    setuptools = next(r for r in requires if r.startswith("setuptools"))
    match = re.fullmatch(r"setuptools>=(\d+)(?:\.\d+)*", setuptools)
    assert match is not None and int(match.group(1)) >= 77  # PEP 639 support


# --- The wheel: the library alone, with its core dependencies only ---------------------------

ROOT = Path(__file__).parents[1]
#: What the library must not need: the viewer's, the demo's and the peers' packages, Dask.
NOT_NEEDED = ("meshcat", "matplotlib", "tqdm", "dask", "distributed", "pink", "mujoco",
              "example_robot_data")  # fmt: skip
#: The demo's top-level folders: never installed under these generic names.
DEMO_PACKAGES = ("robots", "experiments", "examples", "bench", "tests")
#: ``make wheel-test`` sets it: the fresh venv installs the core from PyPI (~4 min).
FROM_PYPI = "WBC_TEST_WHEEL_FROM_PYPI"


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[<>=!;\[ ]", r, maxsplit=1)[0] for r in requirements}


def test_core_dependencies_are_what_the_library_imports():
    assert _names(PYPROJECT["project"]["dependencies"]) == {
        "pin", "proxsuite", "qpsolvers", "scipy", "numpy", "numba"}  # fmt: skip
    imported = set()
    for source in (ROOT / "wbc").rglob("*.py"):
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.Import):
                imported |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                imported.add(node.module.split(".")[0])
    third_party = imported - set(sys.stdlib_module_names) - {"wbc"}
    # pinocchio and coal come with pin; meshcat and its transport only behind wbc.viz's check
    assert third_party == {"numpy", "scipy", "numba", "pinocchio", "coal", "proxsuite",
                           "qpsolvers", "meshcat", "zmq", "tornado", "umsgpack"}  # fmt: skip


def test_the_demo_s_packages_are_behind_named_extras():
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert {"viz", "experiments", "sim", "cluster", "bench", "dev"} <= set(extras)
    assert _names(extras["viz"]) == {"meshcat"}
    assert {"matplotlib", "tqdm", "example-robot-data-loaders"} <= _names(extras["experiments"])
    assert _names(extras["sim"]) == {"mujoco"}
    assert _names(extras["cluster"]) == {"dask"}
    assert {"pin-pink", "embodik"} <= _names(extras["bench"])
    assert PYPROJECT["tool"]["setuptools"]["packages"]["find"]["include"] == ["wbc", "wbc.*"]


def _build_wheel(folder: Path, isolated: bool) -> Path:
    """Build the wheel from a copy of the library (the build leaves nothing in the checkout)."""
    source = folder / "source"
    shutil.copytree(ROOT / "wbc", source / "wbc", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    offline = [] if isolated else ["--no-build-isolation", "--no-index"]
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", *offline, "-w",
                    str(folder / "dist"), str(source)], check=True, timeout=300)  # fmt: skip
    (wheel,) = (folder / "dist").glob("wbc_pinocchio-*.whl")
    return wheel


def _core_requirements(wheel: Path) -> list[str]:
    with zipfile.ZipFile(wheel) as archive:
        tops = {Path(name).parts[0] for name in archive.namelist()}
        info = next(top for top in tops if top.endswith(".dist-info"))
        metadata = archive.read(f"{info}/METADATA").decode()
    assert tops == {"wbc", info}, tops  # the library only: no robots, experiments, examples
    assert "wbc/py.typed" in zipfile.ZipFile(wheel).namelist()
    return [line.split(": ", 1)[1] for line in metadata.splitlines()
            if line.startswith("Requires-Dist: ") and "extra ==" not in line]  # fmt: skip


def test_the_wheel_holds_the_library_and_requires_its_core_only(tmp_path):
    core = _core_requirements(_build_wheel(tmp_path, isolated=False))
    assert _names(core) == _names(PYPROJECT["project"]["dependencies"])


#: Run from a folder outside the checkout: a Panda FrameTask loop under the Panda's published
#: limits (``wbc.limits.PANDA``; the model from its URDF, so without example-robot-data), with
#: the site folder ``argv[3]`` if one is given.
PANDA_LOOP = """
import importlib.util, json, site, sys, time
absent = sys.argv[2].split(",")
if sys.argv[3]:
    site.addsitedir(sys.argv[3])
missing = {name: importlib.util.find_spec(name) is None for name in absent}
start = time.perf_counter()
import numpy as np
import pinocchio as pin
import wbc
imported = time.perf_counter() - start
import wbc.viz
model = pin.buildModelFromUrdf(sys.argv[1])
fingers = [model.getJointId(f"panda_finger_joint{i}") for i in (1, 2)]
model = pin.buildReducedModel(model, fingers, pin.neutral(model))
config = wbc.Configuration(model, np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]))
hand = wbc.FrameTask(config, "panda_hand", gain=20.0)
target = config.get_transform_frame_to_world("panda_hand").copy()
target.translation += np.array([0.05, 0.0, -0.05])
hand.set_target(target)
limit = wbc.limits.PANDA.motion_limit(model, rate_margin=0.05)
controller = wbc.Controller(config, [hand, wbc.PostureTask(config, gain=1.0)], limits=[limit])
start = time.perf_counter()
tick = controller.compute_velocity(config, 0.002)
first = time.perf_counter() - start
for _ in range(1000):
    config.update(config.integrate(tick.q_dot, 0.002))
    tick = controller.compute_velocity(config, 0.002)
try:
    wbc.viz.MeshcatViewer(model, pin.GeometryModel())
    viewer = "started"
except wbc.ViewerError as error:
    viewer = str(error)
print(json.dumps({"missing": missing, "wbc": wbc.__file__, "viewer": viewer,
    "error": float(np.linalg.norm(hand.compute_error(config))), "import_s": imported,
    "first_tick_s": first, "loaded": sorted(set(sys.modules) & set(absent))}))
"""


def _panda_loop(
    python: list[str], cwd: Path, site: Path | None = None, absent: tuple[str, ...] = NOT_NEEDED
) -> dict:
    from example_robot_data.robots_loader import PandaLoader

    urdf = PandaLoader().df_path
    result = subprocess.run(
        [*python, "-c", PANDA_LOOP, urdf, ",".join(absent + DEMO_PACKAGES),
         str(site) if site else ""],
        cwd=cwd, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert all(report["missing"].values()), report["missing"]
    assert report["loaded"] == []
    assert report["error"] < 1e-3  # 7 cm away at the start, 2 s of a gain of 20
    assert report["viewer"].startswith("the meshcat viewer needs meshcat")
    assert "[viz]" in report["viewer"]
    return report


def _core_site(folder: Path, requirements: list[str]) -> None:
    """Links in ``folder`` to the installed files of ``requirements`` and of what they require,
    and to this checkout's ``wbc``: a site folder with the library and its core only."""
    from importlib import metadata

    from packaging.requirements import Requirement

    folder.mkdir()
    (folder / "wbc").symlink_to(ROOT / "wbc")  # its warm kernel cache
    todo, seen = [Requirement(r) for r in requirements], set()
    while todo:
        requirement = todo.pop()
        name = requirement.name.lower().replace("_", "-")
        if name in seen or (requirement.marker and not requirement.marker.evaluate({"extra": ""})):
            continue
        seen.add(name)
        distribution = metadata.distribution(name)
        todo += [Requirement(r) for r in distribution.requires or []]
        for file in distribution.files or []:
            top = file.parts[0]
            if top not in ("..", "__pycache__") and not (folder / top).exists():
                (folder / top).symlink_to(Path(str(distribution.locate_file(top))))


@pytest.mark.timeout(900)  # seconds when the kernels are cached; minutes if it compiles them
def test_wbc_runs_a_panda_loop_without_the_viewer_the_demo_or_dask(tmp_path):
    # This interpreter without its site-packages (-I -S): the checkout's wbc and the installed
    # files of its core dependencies only, from a folder outside the checkout.
    _core_site(tmp_path / "core", PYPROJECT["project"]["dependencies"])
    # (pin's cmeel.prefix folder, linked whole, holds this venv's example-robot-data too)
    absent = tuple(name for name in NOT_NEEDED if name != "example_robot_data")
    report = _panda_loop([sys.executable, "-I", "-S"], tmp_path, tmp_path / "core", absent)
    assert Path(report["wbc"]).parent == tmp_path / "core" / "wbc"


@pytest.mark.slow
@pytest.mark.timeout(1800)  # pip install and a cold kernel cache: minutes on a loaded machine
@pytest.mark.skipif(FROM_PYPI not in os.environ, reason=f"make wheel-test sets {FROM_PYPI}")
def test_the_wheel_in_a_fresh_venv_with_its_core_from_pypi(tmp_path):
    """``make wheel-test``: the wheel (built in isolation) and its core dependencies, from the
    package index, in a new venv; a cold kernel cache there (the first tick compiles)."""
    wheel = _build_wheel(tmp_path, isolated=True)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    start = time.perf_counter()
    subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], check=True,
                   timeout=900)  # fmt: skip
    installed = time.perf_counter() - start
    print(f"\nwheel built; pip install {installed:.0f} s")
    report = _panda_loop([str(python)], tmp_path)
    (site,) = (venv / "lib").glob("python3.*/site-packages")
    assert Path(report["wbc"]).is_relative_to(site)
    print(f"pip install {installed:.0f} s, import {report['import_s']:.1f} s, "
          f"first tick {report['first_tick_s']:.1f} s (cold cache)")  # fmt: skip
    # With example-robot-data added (the experiments extra's requirement): the README's
    # snippet, a Panda FrameTask loop under wbc.limits.PANDA, from a folder outside the checkout.
    (robots,) = [r for r in PYPROJECT["project"]["optional-dependencies"]["experiments"]
                 if r.startswith("example-robot-data")]  # fmt: skip
    subprocess.run([str(python), "-m", "pip", "install", "-q", robots], check=True, timeout=900)
    readme = (ROOT / "README.md").read_text(encoding="utf-8").split("## The library in 15 lines")
    snippet = readme[1].split("```python\n", 1)[1].split("```", 1)[0]
    (tmp_path / "snippet.py").write_text(snippet, encoding="utf-8")
    result = subprocess.run([str(python), "snippet.py"], cwd=tmp_path, capture_output=True,
                            text=True, timeout=900)  # fmt: skip
    assert result.returncode == 0 and "solved" in result.stdout, result.stderr[-3000:]
    print(f"README snippet in the fresh venv: {result.stdout.strip()}")
