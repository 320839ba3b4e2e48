"""Many episodes: jobs on a process pool or Dask, checkpointed rows, and the studies' summaries,
tables and plots."""
