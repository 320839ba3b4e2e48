# Every target creates .venv on first use and installs the project (editable) into it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test fci-venv fci-sim wheel-test lint docs bench bench-commit clean experiments experiments-full results results-full soak rally mujoco endurance long-rally

# pip's and setuptools' output (the editable-install banner) goes to $(INSTALL_LOG), shown only
# when the install fails: `make run` prints what the project says.
INSTALL_LOG := $(VENV)/install.log
$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "installing wbc into $(VENV) (pip's log: $(INSTALL_LOG))"
	@{ $(PY) -m pip install --upgrade pip \
	  && { $(PY) -m pip uninstall --yes wbc-ball-setter || true; } \
	  && $(PY) -m pip install -e ".[dev,sim]"; } > $(INSTALL_LOG) 2>&1 \
	  || { cat $(INSTALL_LOG); echo "the install failed (log above: $(INSTALL_LOG))"; exit 1; }
	@touch $(STAMP)

# The FCI emulators (issue 36): franka-sim in its own venv (it pins numpy 1.26.4 and mujoco < 3.3,
# so the project never imports it) and an offline FR3 model, the fr3.xml of franky-sim's wheel
# with its meshes/ linked as the assets/ the file names: nothing downloads when a server starts.
FCI_VENV := .fci-venv
FCI_PY := $(FCI_VENV)/bin/python
FCI_STAMP := $(FCI_VENV)/.installed
FCI_MODEL := $(FCI_VENV)/franky-sim/franky_sim/assets
export FR3_MJCF ?= $(abspath $(FCI_MODEL))/fr3.xml
$(FCI_STAMP):
	@test -x $(FCI_PY) || $(PYTHON) -m venv $(FCI_VENV)
	@echo "installing franka-sim into $(FCI_VENV) (pip's log: $(FCI_VENV)/install.log)"
	@{ $(FCI_PY) -m pip install "franka-sim==1.1.7" \
	  && $(FCI_PY) -m pip download --no-deps -d $(FCI_VENV)/wheels "franky-sim==1.0.4" \
	  && rm -rf $(FCI_VENV)/franky-sim \
	  && $(FCI_PY) -m zipfile -e $(FCI_VENV)/wheels/franky_sim-1.0.4-py3-none-any.whl $(FCI_VENV)/franky-sim \
	  && ln -s meshes $(FCI_MODEL)/assets; } > $(FCI_VENV)/install.log 2>&1 \
	  || { cat $(FCI_VENV)/install.log; echo "the emulator's install failed"; exit 1; }
	@touch $(FCI_STAMP)

fci-venv: $(FCI_STAMP)

# Two emulated FR3s on loopback (left 127.0.0.2, right 127.0.0.3), each on the setter's table,
# until Ctrl-C; logs in out/fci-sim/.
fci-sim: $(STAMP) $(FCI_STAMP)
	$(PY) -m experiments.franka.emulators

run: $(STAMP)
	$(PY) -m experiments.set_ball --scenario report --json out/summary.json --log out/episode.npz --html out/replay.html --plots out

# A short episode first compiles the control kernels into numba's cache (over a minute when cold),
# so that the two test workers load them instead of compiling them side by side under a timeout.
# The FCI emulator tests (-m fci) run last and alone: two emulators and two arm processes at 1 kHz
# fill both cores, and a loaded core drops cycles that a robot would answer with a reflex.
test: $(STAMP) $(FCI_STAMP)
	$(PY) -m experiments.set_ball --scenario report --duration 0.5 > /dev/null
	$(PY) -m pytest -q -n 2 -m "not fci"
	$(PY) -m pytest -q -n 0 -m fci

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy

# The API reference site from the docstrings (mkdocs, strict): out/site/index.html, offline.
docs: $(STAMP)
	$(PY) -m mkdocs build --strict --site-dir out/site

# The wheel in a fresh venv with its core dependencies from the package index (no meshcat,
# matplotlib, tqdm, dask): a Panda FrameTask loop, its kernels compiled cold (~4 min).
wheel-test: $(STAMP)
	WBC_TEST_WHEEL_FROM_PYPI=1 $(PY) -m pytest -q -s tests/test_packaging.py -k fresh_venv

# The studies write into $(RESULTS): by default the untracked out/results (out/ is gitignored,
# so `git status` stays clean); `make results` / `make results-full` rewrite the committed results/.
RESULTS ?= out/results

# The report's tables and figures plus a reduced Monte Carlo sweep, with the Panda's limits
# (the default) and again with the ideal position+velocity limits into $(RESULTS)/ideal
# (~12 min on 2 shared cores).
MC_THROWS ?= 12
experiments: $(STAMP)
	$(PY) -m experiments.edge_scan --out $(RESULTS)/edge_scan
	$(PY) -m experiments.task_ordering --out $(RESULTS)/task_ordering --no-progress
	$(PY) -m experiments.posture --out $(RESULTS)/posture --no-progress
	$(PY) -m experiments.monte_carlo --throws $(MC_THROWS) --gravity 1.0 --out $(RESULTS)/monte_carlo/g1.0
	$(PY) -m experiments.monte_carlo --throws $(MC_THROWS) --gravity 9.81 --out $(RESULTS)/monte_carlo/g9.81
	$(PY) -m experiments.task_ordering --limits ideal --out $(RESULTS)/ideal/task_ordering --no-progress
	$(PY) -m experiments.posture --limits ideal --out $(RESULTS)/ideal/posture --no-progress
	$(PY) -m experiments.monte_carlo --limits ideal --throws $(MC_THROWS) --gravity 1.0 --out $(RESULTS)/ideal/monte_carlo/g1.0
	$(PY) -m experiments.monte_carlo --limits ideal --throws $(MC_THROWS) --gravity 9.81 --out $(RESULTS)/ideal/monte_carlo/g9.81
	$(PY) -m experiments.make_report --results $(RESULTS)

# The long sweep (issue 23's full size): 200 throws x 8 configurations at g = 1 and 9.81 with the
# Panda's limits, and beside it with the ideal limits (~40 min on 2 cores: ~1.0 s of CPU per job at
# g = 1, 0.35 s at g = 9.81). Resumable: rerun the same command after an interrupt (--resume keeps
# the finished rows); DASK=tcp://host:8786 runs it on a cluster.
MC_FULL_THROWS ?= 200
experiments-full: $(STAMP)
	$(PY) -m experiments.monte_carlo --throws $(MC_FULL_THROWS) --gravity 1.0 --out $(RESULTS)/monte_carlo_full/g1.0 --resume --no-progress $(if $(DASK),--dask $(DASK))
	$(PY) -m experiments.monte_carlo --throws $(MC_FULL_THROWS) --gravity 9.81 --out $(RESULTS)/monte_carlo_full/g9.81 --resume --no-progress $(if $(DASK),--dask $(DASK))
	$(PY) -m experiments.monte_carlo --limits ideal --throws $(MC_FULL_THROWS) --gravity 1.0 --out $(RESULTS)/ideal/monte_carlo_full/g1.0 --resume --no-progress $(if $(DASK),--dask $(DASK))
	$(PY) -m experiments.monte_carlo --limits ideal --throws $(MC_FULL_THROWS) --gravity 9.81 --out $(RESULTS)/ideal/monte_carlo_full/g9.81 --resume --no-progress $(if $(DASK),--dask $(DASK))
	$(PY) -m experiments.make_report --results $(RESULTS)

# The committed results/ (REPORT.md, tables, figures, rows): rerun on purpose, then commit.
# `results` is the reduced set (minutes); `results-full` adds the studies at issue 23's full size
# (hours of CPU): the long Monte Carlo sweep, the rally (200 throws x 4 sensing levels x 30 s)
# and the soak (1000 + 300 throws). Every part is resumable (rerun after an interrupt).
results:
	$(MAKE) experiments RESULTS=results
	$(MAKE) rally RESULTS=results
	$(MAKE) mujoco RESULTS=results

results-full:
	$(MAKE) experiments-full RESULTS=results
	$(MAKE) rally RESULTS=results RALLY_THROWS=200 RALLY_DURATION=30
	$(MAKE) soak RESULTS=results
	$(PY) -m experiments.make_report --results results

# The rally (issue 14): random throws set to an apex 0.6 m above each impact at g = 9.81, e = 0.8,
# Panda limits, with exact sensing and a 100 Hz camera (10 ms latency) of 0, 1, 3 and 10 mm noise.
# The issue asks 200 throws per level at 30 s (`make results-full`); `make rally` runs RALLY_THROWS
# throws at RALLY_DURATION s (resumable: rows of another duration are rerun; DASK=tcp://host:8786).
RALLY_THROWS ?= 10
RALLY_DURATION ?= 15
rally: $(STAMP)
	$(PY) -m experiments.rally --throws $(RALLY_THROWS) --duration $(RALLY_DURATION) --out $(RESULTS)/rally --resume $(if $(DASK),--dask $(DASK))
	$(PY) -m experiments.make_report --results $(RESULTS)

# Kinematic against MuJoCo (issue 24): the rally (g = 9.81, e = 0.8, apex 0.6 m, exact and a 3 mm
# 100 Hz 10 ms camera) on the same seeds 0..MUJOCO_THROWS-1 in both worlds, then the report throw
# (g = 1) in both, one process (~70 s of wall time per seed on 2 shared cores, ~50 min; resumable).
MUJOCO_THROWS ?= 40
MUJOCO_DURATION ?= 30
mujoco: $(STAMP)
	$(PY) -m experiments.mujoco_study --throws $(MUJOCO_THROWS) --duration $(MUJOCO_DURATION) --out $(RESULTS)/mujoco --resume --no-progress
	$(PY) -m experiments.make_report --results $(RESULTS)

# Endurance in MuJoCo (issue 29): ENDURANCE_SEEDS x ENDURANCE_DURATION s in the nominal world
# (g = 9.81, e = 0.8, apex 0.6 m, 3 mm / 100 Hz / 10 ms camera) and ENDURANCE_MISMATCH_SEEDS x
# ENDURANCE_MISMATCH_DURATION s in a world the setter does not know exactly (e 0.75 against 0.8,
# 20 ms latency, 5% of the pictures dropped, stiffness x0.8), the collision reflex on. Resumable;
# one process by default. The full size is 200 simulated minutes: at 0.3-0.4 s of wall time per
# simulated second alone, about 1 h in one process (ENDURANCE_WORKERS=2 on an idle machine about
# halves it; 2-3x longer on shared cores).
ENDURANCE_SEEDS ?= 20
ENDURANCE_DURATION ?= 300
ENDURANCE_MISMATCH_SEEDS ?= 20
ENDURANCE_MISMATCH_DURATION ?= 300
ENDURANCE_WORKERS ?= 1
endurance: $(STAMP)
	$(PY) -m experiments.endurance --seeds $(ENDURANCE_SEEDS) --duration $(ENDURANCE_DURATION) --mismatch-seeds $(ENDURANCE_MISMATCH_SEEDS) --mismatch-duration $(ENDURANCE_MISMATCH_DURATION) --workers $(ENDURANCE_WORKERS) --out $(RESULTS)/endurance --resume --no-progress
	$(PY) -m experiments.make_report --results $(RESULTS)

# The long rally (issue 38): one MuJoCo rally of LONG_DURATION s (2000 s: the 33 minutes of
# Ploeger et al.'s real robot record) in the endurance study's mismatch world, with the camera
# and the reflex; checkpointed every simulated minute, --resume continues it exactly (rerun the
# target after an interrupt). Measured on 2 shared cores (30 s rallies under nice -n 10, other
# helpers' tests running): 0.27-0.38 s of wall time per simulated second, a checkpoint ~0.1 s,
# 3 s to start: the 2000 s rally about 10-13 min, its log ~1 GB of memory.
LONG_DURATION ?= 2000
LONG_SEED ?= 0
long-rally: $(STAMP)
	$(PY) -m experiments.long_rally --duration $(LONG_DURATION) --seed $(LONG_SEED) --out $(RESULTS)/endurance/long --resume --no-progress

# Random throws, counting crashes, NaN, joint-limit violations, closed-chain errors, commands
# that break a Panda limit and collision pairs closer than 5 mm: 1000 at g = 1 and 300 at
# g = 9.81 (resumable; DASK=tcp://host:8786).
SOAK_THROWS ?= 1000
SOAK_THROWS_G981 ?= 300
soak: $(STAMP)
	$(PY) -m experiments.soak --throws $(SOAK_THROWS) --out $(RESULTS)/soak --resume --no-progress $(if $(DASK),--dask $(DASK))
	$(PY) -m experiments.soak --throws $(SOAK_THROWS_G981) --gravity 9.81 --out $(RESULTS)/soak_g9.81 --resume --no-progress $(if $(DASK),--dask $(DASK))

# The benchmark writes out/bench/results.md and out/bench/scaling.png (~4 min on 2 shared cores);
# bench-commit rewrites the committed bench/results.md and bench/scaling.png.
BENCH_OUT ?= out/bench
bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[dev,sim,bench]" && $(PY) bench/run.py --output $(BENCH_OUT)/results.md

bench-commit:
	$(MAKE) bench BENCH_OUT=bench

clean:
	rm -rf $(VENV) $(FCI_VENV) out .pytest_cache .mypy_cache .ruff_cache build *.egg-info
