"""The long MuJoCo rally: interrupted after a checkpoint and resumed, it ends as the
uninterrupted run does, key by key and row by row (timings aside); a corrupt, cut-short,
another run's or other code's checkpoint is refused with one line."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from bench.compare_episodes import differences
from experiments import long_rally
from experiments.setter.loop import EpisodeLoop
from experiments.setter.studies import snapshot

pytest.importorskip("mujoco")

#: A short rally with two checkpoints (0.8 s, 1.6 s): the interrupted run stops at 1.6 s,
#: before its second checkpoint, and goes on from the first.
ARGV = ["--duration", "2", "--checkpoint-every", "0.8", "--seed", "2", "--no-progress",
        "--keep-log"]  # fmt: skip
#: The log's wall-time columns.
TIMING_COLUMNS = ("tick_time", "control_time", "solve_time")


def _run(out: Path, *extra: str) -> int:
    return long_rally.main([*ARGV, "--out", str(out), *extra])


def _interrupt_after_first_checkpoint(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Ctrl-C on the first part of the loop run after the first checkpoint; the ticks each
    checkpoint held."""
    saved: list[int] = []
    save, run = snapshot.Checkpoints.save, EpisodeLoop.run

    def save_and_count(self, episode, *args, **kwargs):
        saved.append(episode.loop.k)
        return save(self, episode, *args, **kwargs)

    def run_then_interrupt(self, until=None):
        run(self, until)
        if saved:
            raise KeyboardInterrupt

    monkeypatch.setattr(snapshot.Checkpoints, "save", save_and_count)
    monkeypatch.setattr(EpisodeLoop, "run", run_then_interrupt)
    return saved


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("uninterrupted")
    assert _run(out) == 0
    return out


@pytest.mark.parametrize("stale", [False, True], ids=["fresh-folder", "over-another-run"])
def test_a_resumed_rally_ends_as_the_uninterrupted_one(
    uninterrupted, tmp_path, monkeypatch, capsys, stale
):
    if stale:  # another seed's checkpoint in the folder: a run without --resume starts over
        with monkeypatch.context() as patch:
            _interrupt_after_first_checkpoint(patch)
            with pytest.raises(SystemExit):
                _run(tmp_path, "--seed", "3")
        assert (tmp_path / "checkpoint" / "state.pkl").is_file()
    with monkeypatch.context() as patch:
        saved = _interrupt_after_first_checkpoint(patch)
        with pytest.raises(SystemExit) as ended:
            _run(tmp_path)
    assert ended.value.code == 130 and saved == [400]
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("interrupted by SIGINT at 1.6 s: the checkpoint at 0.8 s is kept")
    assert not (tmp_path / "summary.json").exists()
    assert _run(tmp_path, "--resume") == 0
    first = json.loads((uninterrupted / "summary.json").read_text())
    resumed = json.loads((tmp_path / "summary.json").read_text())
    assert (first["starts"], resumed["starts"]) == (1, 2)
    assert resumed["command"] == first["command"].replace(str(uninterrupted), str(tmp_path))
    for key in ("starts", "command"):
        first.pop(key), resumed.pop(key)
    differ, _ = differences(first, resumed, atol=0.0)
    assert differ == [], differ
    assert first["impacts"] >= 2, "the rally must bounce across the checkpoint to test it"
    with np.load(uninterrupted / "log.npz") as a, np.load(tmp_path / "log.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        changed = [name for name in a.files if name not in TIMING_COLUMNS
                   and not np.array_equal(a[name], b[name], equal_nan=True)]  # fmt: skip
    assert changed == [], f"log columns that differ after the resume: {changed}"
    assert not (tmp_path / "checkpoint").exists(), "the checkpoint is removed at the end"


@pytest.fixture
def checkpointed(tmp_path, monkeypatch) -> Path:
    """An interrupted run's output folder, with its checkpoint at 0.8 s."""
    with monkeypatch.context() as patch:
        _interrupt_after_first_checkpoint(patch)
        with pytest.raises(SystemExit):
            _run(tmp_path)
    assert (tmp_path / "checkpoint" / "state.pkl").is_file()
    assert (tmp_path / "checkpoint" / ".gitignore").read_text() == "*\n"
    return tmp_path


def _refusal(capsys, out: Path, *extra: str) -> str:
    capsys.readouterr()
    with pytest.raises(SystemExit) as ended:
        _run(out, "--resume", *extra)
    assert ended.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def test_a_corrupt_checkpoint_is_refused_with_one_line(checkpointed, capsys):
    (checkpointed / "checkpoint" / "state.pkl").write_bytes(b"not a snapshot at all")
    assert "is not an episode snapshot; delete it" in _refusal(capsys, checkpointed)


def test_a_checkpoint_cut_short_is_refused(checkpointed, capsys):
    state = checkpointed / "checkpoint" / "state.pkl"
    state.write_bytes(state.read_bytes()[: state.stat().st_size // 2])
    assert "cannot be loaded" in _refusal(capsys, checkpointed)


def test_a_missing_chunk_is_refused(checkpointed, capsys):
    for chunk in (checkpointed / "checkpoint").glob("rows_*.npz"):
        chunk.unlink()
    assert "cannot be read" in _refusal(capsys, checkpointed)


def test_another_runs_checkpoint_is_refused(checkpointed, capsys):
    err = _refusal(capsys, checkpointed, "--seed", "3")
    assert "is another run's (seed 2 (now 3))" in err


def test_other_codes_checkpoint_is_refused(checkpointed, capsys, monkeypatch):
    monkeypatch.setattr(snapshot, "code_hash", lambda: "0123456789abcdef")
    assert "was written by other code" in _refusal(capsys, checkpointed)


def test_a_view_of_native_memory_is_not_pickled_silently():
    import io

    import mujoco

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom "
                                           "size='0.1'/></body></worldbody></mujoco>")  # fmt: skip
    data = mujoco.MjData(model)
    with pytest.raises(pickle.PicklingError, match="memory NumPy does not own"):
        snapshot.SnapshotPickler(io.BytesIO(), {}, {}).dump({"q": data.qpos[:3]})


def test_an_array_a_compiled_function_returned_is_pickled_as_a_copy(dual_panda):
    # the frame Jacobians a configuration caches come from numba (memory numba's runtime owns,
    # viewed by no one else): the snapshot of a 540 s rally stopped on one before this
    import io

    from wbc import Configuration

    config = Configuration(dual_panda.model, dual_panda.q_home)
    jacobian = config.get_frame_jacobian(dual_panda.paddle_frame)
    assert type(jacobian.base).__name__ == snapshot.NUMBA_OWNER
    buffer = io.BytesIO()
    snapshot.SnapshotPickler(buffer, {}, {}).dump((jacobian, jacobian[:3]))
    buffer.seek(0)
    loaded, rows = snapshot.SnapshotUnpickler(buffer, {}, {}).load()
    assert np.array_equal(loaded, jacobian) and np.array_equal(rows, jacobian[:3])
    assert np.shares_memory(loaded, rows)  # and a view of it stays its view


def test_a_view_of_an_array_stays_a_view():
    import io

    base = np.arange(12.0)
    buffer = io.BytesIO()
    snapshot.SnapshotPickler(buffer, {}, {}).dump((base, base[2:8].reshape(2, 3)))
    buffer.seek(0)
    loaded, view = snapshot.SnapshotUnpickler(buffer, {}, {}).load()
    loaded[4] = -1.0
    assert view[0, 2] == -1.0 and view.shape == (2, 3)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--checkpoint-every", "0"], "--checkpoint-every must be > 0 s, got 0.0"),
        (["--duration", "-1"], "--duration must be > 0, got -1.0"),
        (["--condition", "windy"], "argument --condition: invalid choice: 'windy'"),
    ],
)
def test_bad_values_exit_2_with_one_line(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as ended:
        long_rally.main([*argv, "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert ended.value.code == 2 and len(err.splitlines()) == 1 and needle in err, err
