"""A Dask cluster for the studies, checked before anything is submitted.

A job (:class:`~experiments.setter.studies.sweep.Job`) travels to the workers by reference to its module,
so each worker (and the scheduler, which may unpickle a task to place it) must import
``experiments`` from a checkout of this project: docs/cluster.md starts them with ``PYTHONPATH``
set to it. :func:`cluster_problem` asks every worker and the scheduler to import the jobs' module,
and says what to fix, in one line, if one cannot.
"""

from __future__ import annotations

from pathlib import Path

from experiments.setter.studies import sweep

#: How long to wait for the scheduler and for its first worker (s).
CONNECT_TIMEOUT = 10.0
#: The fix a refusal names.
FIX = (
    "start the scheduler and the workers with PYTHONPATH set to this checkout "
    f"({Path(__file__).resolve().parents[3]}), as docs/cluster.md shows"
)


def jobs_module_file() -> str:
    """Where this process imports the jobs' module from (run on each worker by the check: the
    call itself fails there if the worker cannot import ``experiments``)."""
    return str(Path(sweep.__file__).resolve())


def cluster_problem(address: str) -> str | None:
    """Why the studies cannot run on the Dask scheduler at ``address`` (one line naming the fix),
    or None if it has workers and they and it import the jobs."""
    try:
        from distributed import Client
    except ImportError:
        return "--dask needs dask.distributed: pip install -e '.[cluster]'"
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as error:
        return f"--dask {address}: no scheduler answers ({type(error).__name__}); {FIX}"
    with client:
        try:
            client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
        except TimeoutError:
            return f"--dask {address}: the scheduler has no workers; {FIX}"
        answers = client.run(jobs_module_file, on_error="return")
        failed = sorted(
            name for name, answer in answers.items() if isinstance(answer, BaseException)
        )
        if failed:
            first = answers[failed[0]]
            return (
                f"--dask {address}: {len(failed)} of {len(answers)} workers cannot import the "
                f"jobs ({type(first).__name__}: {first}); {FIX}"
            )
        try:
            client.run_on_scheduler(jobs_module_file)
        except Exception as error:  # the scheduler's own exception, whatever it is
            return (
                f"--dask {address}: the scheduler cannot import the jobs "
                f"({type(error).__name__}: {error}); {FIX}"
            )
    return None
