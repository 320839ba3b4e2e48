"""What every command line of the experiments shares: errors are one line and exit status 2.

Besides the parser, the checks that must run before any simulation: output paths that cannot be
written (:func:`unwritable_reason`, :func:`check_outputs`) and episode logs too large to allocate
(:func:`check_log_size`). Each returns the error message (or None), so a caller reports it
through its parser: one line on stderr, status 2, and nothing simulated.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable, Hashable, Iterable
from pathlib import Path
from typing import Any, NoReturn

from wbc import OutputPathError
from wbc.files import output_target

#: Default folder of every study's outputs: untracked (``out/`` is gitignored). ``make results``
#: writes the committed ``results/`` instead.
OUT = Path("out") / "results"

#: Upper estimate of one episode tick's log (bytes): ~60 float64 columns on the dual Panda.
LOG_BYTES_PER_TICK = 512
#: The largest episode log a command line agrees to allocate (bytes).
MAX_LOG_BYTES = 2 * 1024**3


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with each option's default, except for flags and options without one."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (no usage dump) and status 2;
    ``--help`` shows every option's default."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _integer(text: str, lowest: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be >= {lowest} (an integer), got {text!r}"
        ) from None
    if value < lowest:
        raise argparse.ArgumentTypeError(f"must be >= {lowest} (an integer), got {value}")
    return value


def count(text: str) -> int:
    """An argparse ``type``: an integer >= 1 (workers, throws, seeds); else one line, status 2."""
    return _integer(text, 1)


def natural(text: str) -> int:
    """An argparse ``type``: an integer >= 0 (a seed or a first seed: NumPy's generators take no
    negative seed; a number of seeds that may be 0); else one line, status 2."""
    return _integer(text, 0)


def check_inputs(parser: argparse.ArgumentParser, folders: Iterable[tuple[str, Path]] = ()) -> None:
    """Exit through ``parser.error`` (status 2, one line) on the first input folder that is not
    one; ``folders`` are ``(option, path)`` pairs of folders to read from."""
    for option, path in folders:
        if not Path(path).is_dir():
            what = "is not a folder" if Path(path).exists() else "does not exist"
            parser.error(f"{option}: {path} {what}")


def unwritable_reason(path: Path, folder: bool = False) -> str | None:
    """Why ``path`` (a file, or a folder if ``folder``) cannot be written, or None if it can.

    A file must be a regular file or absent (:func:`wbc.files.output_target`: a device, a FIFO,
    a socket or a folder, also through a symbolic link, is refused, since a write would replace
    it); a folder must be a folder or absent. The folder that will hold it, or its first existing
    ancestor (the missing folders are made later), must accept a new file: that is tried, with a
    temporary file removed at once (``os.access`` says yes to root even on ``/proc``).
    """
    path = Path(path)
    if not folder:
        try:
            path = output_target(path)
        except OutputPathError as error:
            return str(error)
    elif path.exists() and not path.is_dir():
        return f"{path} is not a folder"
    existing = path if folder else path.parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        return f"cannot write {path}: {existing} is not a folder"
    refused = _creation_refused(existing)
    if refused is not None:
        return f"cannot write {path}: {existing} does not accept new files ({refused})"
    return None


def _creation_refused(folder: Path) -> str | None:
    """The system's reason why ``folder`` does not accept a new file, or None if it does."""
    try:
        handle, name = tempfile.mkstemp(prefix=".write-test-", dir=folder)
    except OSError as error:
        return error.strerror or type(error).__name__
    os.close(handle)
    os.unlink(name)
    return None


def check_outputs(
    parser: argparse.ArgumentParser,
    files: Iterable[tuple[str, Path | None]] = (),
    folders: Iterable[tuple[str, Path | None]] = (),
) -> None:
    """Exit through ``parser.error`` (status 2, one line) on the first unwritable output;
    ``files``/``folders`` are ``(option, path)`` pairs, None paths are skipped."""
    for option, path, folder in [(o, p, False) for o, p in files] + [
        (o, p, True) for o, p in folders
    ]:
        reason = None if path is None else unwritable_reason(path, folder)
        if reason is not None:
            parser.error(f"{option}: {reason}")


def check_rows(
    parser: argparse.ArgumentParser, path: Path, key_of_row: Callable[[dict[str, Any]], Hashable]
) -> None:
    """Exit through ``parser.error`` if the checkpoint ``path`` exists and cannot be read back
    (:func:`experiments.setter.studies.checkpoint.read_rows`: the file and its line, one line, status 2)."""
    from experiments.setter.errors import CheckpointError
    from experiments.setter.studies.checkpoint import read_rows

    if path.is_file():
        try:
            read_rows(path, key_of_row)
        except CheckpointError as error:
            parser.error(str(error))


def check_cluster(parser: argparse.ArgumentParser, address: str | None) -> None:
    """Exit through ``parser.error`` (one line naming the fix, status 2) unless the Dask scheduler
    at ``address`` (None: no cluster) has workers that import the jobs
    (:func:`experiments.setter.studies.cluster.cluster_problem`)."""
    if address is None:
        return
    from experiments.setter.studies.cluster import cluster_problem

    problem = cluster_problem(address)
    if problem is not None:
        parser.error(problem)


def check_duration(parser: argparse.ArgumentParser, duration: float, dt: float) -> None:
    """Exit through ``parser.error`` unless ``--duration`` is a finite number > 0 whose log at
    ``dt`` can be allocated."""
    if not math.isfinite(duration) or duration <= 0:
        parser.error(f"--duration must be > 0, got {duration}")
    too_long = check_log_size(duration, dt)
    if too_long is not None:
        parser.error(too_long)


def check_log_size(duration: float, dt: float) -> str | None:
    """Why an episode of ``duration`` s at ``dt`` s cannot be logged, or None if it can: its
    log is allocated up front, at most :data:`MAX_LOG_BYTES`."""
    ticks = duration / dt
    if ticks * LOG_BYTES_PER_TICK <= MAX_LOG_BYTES:
        return None
    longest = MAX_LOG_BYTES // LOG_BYTES_PER_TICK * dt
    return (
        f"--duration {duration:g} s at --dt {dt:g} s is {ticks:.3g} ticks, a log of "
        f"{ticks * LOG_BYTES_PER_TICK / 1024**3:.3g} GiB; the maximum is {longest:g} s "
        f"at this dt ({MAX_LOG_BYTES / 1024**3:g} GiB)"
    )
