"""The Monte Carlo sweep: jobs, outputs, atomic rows, and identical rows on any executor."""

from __future__ import annotations

import numpy as np
import pytest

from experiments import monte_carlo
from experiments.setter.studies.checkpoint import read_rows, rows_to_csv
from experiments.setter.studies.episode_job import EpisodeJob
from experiments.setter.studies.sweep import comparable, open_executor, run_job, run_jobs


def _small_jobs():
    # g = 9.81: the first impact comes within ~1 s, so each episode is short
    return monte_carlo.build_jobs(1, 9.81, solvers=("qp",), duration=2.0, max_bounces=2)


def test_build_jobs_grid_and_bounce_configuration():
    jobs = monte_carlo.build_jobs(3, 1.0)
    assert len(jobs) == 3 * 8
    assert len({job.config_name for job in jobs}) == 8
    counted = [job for job in jobs if job.max_bounces != 1]
    assert {job.config_name for job in counted} == {"normal-first/posture-on/qp"}
    assert [job.seed for job in jobs[:8]] == [0] * 8  # seed-major


def test_run_job_row_and_early_stop():
    row = run_job(EpisodeJob("report", 0, 1.0, duration=30.0, max_bounces=1))
    assert row["reachable"] and row["caught"] and row["bounces"] == 1
    assert row["xy_speed_after"] < 0.01
    assert row["sim_time"] < 3.0  # stopped at the first impact (~1.4 s), not after 30 s


def test_outputs_from_rows_read_back(tmp_path):
    rows = [run_job(job) for job in _small_jobs()[:2]]
    path = tmp_path / "rows.csv"
    path.write_bytes(rows_to_csv(rows))
    back = read_rows(path)
    summary = monte_carlo.write_outputs(back, tmp_path, 9.81)
    assert set(summary) == {row["config"] for row in rows}
    for name in ("summary.json", "summary.md", "cdf_xy_speed_after.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def _same_rows(a, b):
    a, b = comparable(a), comparable(b)
    assert len(a) == len(b)
    for left, right in zip(a, b, strict=True):
        assert left.keys() == right.keys()
        # A tick the QP leaves unsolved (position-first at g = 9.81 under the Panda's motion
        # limit: ProxQP stops short on a saturated box) applies the higher levels' solution, and
        # where it stops depends on round-off: such episodes agree in their outcome only.
        settled = left["unsolved_ticks"] == 0 and right["unsolved_ticks"] == 0
        for key in left if settled else ("config", "seed", "reachable", "caught", "bounces"):
            x, y = left[key], right[key]
            if isinstance(x, float) and isinstance(y, float):
                # ProxQP is deterministic to round-off only (README); the normal error is an
                # arccos near 1, which turns round-off eps into sqrt(eps) ~ 1e-8 rad
                assert x == pytest.approx(y, rel=1e-7, abs=1e-7, nan_ok=True), key
            else:
                assert x == y, key


def test_local_pool_and_dask_local_cluster_give_the_same_rows():
    distributed = pytest.importorskip("distributed")
    jobs = _small_jobs()
    with open_executor(workers=2) as pool:
        local = run_jobs(jobs, pool, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address="127.0.0.1:0",  # None still serves HTTP on 8787: warns when it is taken
    ) as cluster:  # fmt: skip
        assert cluster.scheduler.http_server.port not in (0, 8787)  # a free port of its own
        remote = monte_carlo.run_sweep(jobs, _tmp_out(), dask_address=cluster.scheduler_address,
                                       progress=False)  # fmt: skip
    _same_rows(local, remote)
    assert any(row["unsolved_ticks"] == 0 for row in local)  # compared in full
    assert np.all([row["caught"] for row in local if row["reachable"]])


def _tmp_out():
    import tempfile
    from pathlib import Path

    return Path(tempfile.mkdtemp(prefix="mc-dask-"))
