"""An episode under way saved between two ticks, and loaded to continue it exactly (issue 38).

:meth:`Checkpoints.save` pickles a running episode (a
:class:`~experiments.setter.rally_episode.RallyRun`: the setter with its solvers' warm starts,
the belief with its random generator, the world with MuJoCo's model and data, the log so far)
into a folder; :meth:`Checkpoints.load` gives it back, and the episode goes on as if it had never
stopped. The pickle (:class:`SnapshotPickler`) is the episode's own objects, with four
exceptions:

- the shared read-only models (the dual Panda, the setter's collision model:
  :class:`~experiments.setter.studies.sweep.SetterModels`) are named, not pickled, and taken
  from the loading process's models: 250 MB less per snapshot;
- the log's time series: the rows since the last snapshot go to a chunk of their own
  (``rows_<first>_<end>.npz``), so that a snapshot writes only its new rows, and the rows not
  run yet are kept as one row each (they are as allocated);
- a NumPy view of another array is pickled as that view (plain pickling copies it, and the two
  would no longer share memory); a view on memory NumPy does not own (Pinocchio's, MuJoCo's)
  is refused: its owner rebuilds it on load instead (``__getstate__`` / ``__setstate__`` of
  :class:`wbc.Configuration`, :class:`wbc.CollisionAvoidance`,
  :class:`~experiments.mujoco.world.MujocoWorld`; the reflex monitor rebuilds its views of its
  own arrays too, so that the world pickles with any pickler);
- a Pinocchio geometry model that copies a shared one with other collision pairs (a
  :class:`wbc.CollisionAvoidance`'s own copy: coal's convex shapes do not pickle) is pickled as
  the shared model's name, its pairs and its placements.

``state.pkl`` starts with a header: the format, the run's identity (its arguments, any plain
data) and a hash of the code that wrote it (the ``.py`` files of wbc, experiments and robots). A
snapshot of another run or of other code, or a file that is cut short or not a snapshot, is
refused with a :class:`~experiments.setter.errors.CheckpointError` naming the file and the fix.
"""

from __future__ import annotations

import hashlib
import io
import pickle
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from experiments.setter.errors import CheckpointError
from experiments.setter.rally_episode import RallyRun
from experiments.setter.record.storage import write_bytes_atomically

from .sweep import SetterModels

#: The first bytes of a snapshot's ``state.pkl``, and its format.
MAGIC = b"wbc-episode-snapshot\n"
FORMAT = 1
#: The packages whose ``.py`` files make the code hash.
CODE = ("wbc", "experiments", "robots")
ROOT = Path(__file__).resolve().parents[3]


def code_hash(root: Path = ROOT) -> str:
    """SHA-256 (hex, 16 digits) of the ``.py`` files of :data:`CODE` under ``root``, by path."""
    digest = hashlib.sha256()
    for package in CODE:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def _view_of(
    base: np.ndarray, offset: int, shape: tuple[int, ...], strides: tuple[int, ...],
    dtype: np.dtype, writeable: bool,
) -> np.ndarray:  # fmt: skip
    """The view ``shape``/``strides`` of ``base``'s memory from byte ``offset``."""
    view = np.ndarray(shape, dtype, buffer=base, offset=offset, strides=strides)
    view.setflags(write=writeable and base.flags.writeable)
    return view


#: The Python buffers an array may be made on (unpickling makes arrays on them, for one).
PYTHON_BUFFERS = (bytes, bytearray, memoryview)


#: The owner numba's runtime gives an array a compiled function returned: memory no one else
#: views, pickled as a copy like an array that owns its memory (a frame Jacobian, for one).
NUMBA_OWNER = "_MemInfo"


def _owner(array: np.ndarray) -> np.ndarray | None:
    """The array whose memory ``array`` views: the first one up its bases that owns its memory,
    lies on a Python buffer (:data:`PYTHON_BUFFERS`) or was allocated by numba
    (:data:`NUMBA_OWNER`); None: memory of a native object's."""
    while True:
        base = array.base
        if base is None or isinstance(base, PYTHON_BUFFERS) or type(base).__name__ == NUMBA_OWNER:
            return array
        base = getattr(base, "base", None) if type(base).__name__ == "DummyArray" else base
        if not isinstance(base, np.ndarray):  # as_strided's DummyArray keeps the array it views
            return None
        array = base


def _geometry_copy(
    source: pin.GeometryModel, pairs: list[tuple[int, int]], placements: list[pin.SE3]
) -> pin.GeometryModel:
    """``source`` copied with the collision ``pairs`` and the geometries' ``placements``."""
    copy = source.copy()
    copy.removeAllCollisionPairs()
    for first, second in pairs:
        copy.addCollisionPair(pin.CollisionPair(first, second))
    for geometry, placement in zip(copy.geometryObjects, placements, strict=True):
        geometry.placement = placement
    return copy


def _geometry_names(model: pin.GeometryModel) -> list[str]:
    return [geometry.name for geometry in model.geometryObjects]


class SnapshotPickler(pickle.Pickler):
    """Pickles an episode with the exceptions of the module docstring: ``shared`` (name ->
    object) and ``rows`` (column name -> the log's array) are named, not pickled."""

    def __init__(
        self, file: io.BytesIO, shared: Mapping[str, Any], rows: Mapping[str, np.ndarray]
    ) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._named = {id(obj): ("shared", name) for name, obj in shared.items()}
        self._named.update({id(array): ("rows", name) for name, array in rows.items()})
        self._models = [obj for obj in shared.values() if isinstance(obj, pin.GeometryModel)]

    def persistent_id(self, obj: Any) -> tuple[str, str] | None:
        """The name of a shared object or of a log column, else None (pickled)."""
        return self._named.get(id(obj))

    def reducer_override(self, obj: Any) -> Any:
        """Views and geometry copies (module docstring); NotImplemented: the usual pickling."""
        if isinstance(obj, np.ndarray) and obj.base is not None:
            owner = _owner(obj)
            if owner is None or obj.dtype.hasobject:
                raise pickle.PicklingError(
                    f"a {obj.shape} array viewing memory NumPy does not own "
                    f"({type(obj.base).__name__}): its owner must rebuild it on load (__setstate__)"
                )
            if owner is obj:
                return NotImplemented  # an array on a Python buffer: pickled as a copy
            offset = obj.__array_interface__["data"][0] - owner.__array_interface__["data"][0]
            return _view_of, (owner, offset, obj.shape, obj.strides, obj.dtype,
                              bool(obj.flags.writeable))  # fmt: skip
        if isinstance(obj, pin.GeometryModel):
            for model in self._models:
                if _geometry_names(model) == _geometry_names(obj):
                    pairs = [(p.first, p.second) for p in obj.collisionPairs]
                    placements = [pin.SE3(g.placement) for g in obj.geometryObjects]
                    return _geometry_copy, (model, pairs, placements)
            raise pickle.PicklingError(
                "a geometry model that copies none of the shared ones: coal's shapes do not pickle"
            )
        return NotImplemented


class SnapshotUnpickler(pickle.Unpickler):
    """Loads what :class:`SnapshotPickler` wrote, with the named objects given back."""

    def __init__(
        self, file: io.BufferedReader, shared: Mapping[str, Any], rows: Mapping[str, np.ndarray]
    ) -> None:
        super().__init__(file)
        self._objects = {("shared", k): v for k, v in shared.items()}
        self._objects.update({("rows", k): v for k, v in rows.items()})

    def persistent_load(self, pid: Any) -> Any:
        """The named object ``pid``; an unknown name is a snapshot of something else."""
        try:
            return self._objects[tuple(pid)]
        except (KeyError, TypeError):
            raise pickle.UnpicklingError(f"the snapshot names an unknown object {pid!r}") from None


def shared_objects(models: SetterModels) -> dict[str, Any]:
    """The objects a snapshot names instead of pickling them."""
    return {"robot": models.robot, "collision_model": models.collision_model}


class Checkpoints:
    """The checkpoints of one run in ``folder``: ``identity`` (plain data) names the run and
    is checked on load, ``models`` are the shared objects (:func:`shared_objects`).

    :meth:`save` writes the log rows since the last save as a chunk, then ``state.pkl``
    atomically (until it is replaced, the previous checkpoint stays valid); :meth:`load` gives
    the last one back; :meth:`clear` starts over. The chunks a checkpoint reads are the ones its
    run wrote (known in memory since the start or the load, never guessed from the folder)."""

    def __init__(self, folder: Path, identity: dict[str, Any], models: SetterModels) -> None:
        self.folder, self.identity, self.models = folder, identity, models
        self.path = folder / "state.pkl"
        self._chunks: list[tuple[int, int, str]] = []

    @property
    def exists(self) -> bool:
        """Whether a checkpoint is there to load."""
        return self.path.is_file()

    def clear(self) -> None:
        """Start over: whatever the folder holds is removed."""
        shutil.rmtree(self.folder, ignore_errors=True)
        self._chunks = []

    def save(self, run: RallyRun, notes: dict[str, Any] | None = None) -> Path:
        """Write ``run`` (between two ticks); ``notes``: plain data kept in the header
        (:func:`read_header`), not checked. Returns ``state.pkl``'s path."""
        log, k, folder = run.log, run.loop.k, self.folder
        if log.record_conditions:
            raise CheckpointError("a checkpoint needs record_conditions=False (its rows come late)")
        folder.mkdir(parents=True, exist_ok=True)
        (folder / ".gitignore").write_text("*\n")  # a checkpoint is never committed
        first = self._chunks[-1][1] if self._chunks else 0
        if k > first:
            buffer = io.BytesIO()
            columns_now = {name: array[first:k] for name, array in log.arrays.items()}
            np.savez(buffer, **columns_now)  # type: ignore[arg-type]  # numpy's stub: **kwargs
            name = f"rows_{first:09d}_{k:09d}.npz"
            write_bytes_atomically(folder / name, buffer.getvalue())
            self._chunks.append((first, k, name))
        columns = {
            name: (array.shape, array.dtype.str, array[k].copy() if k < len(array) else None)
            for name, array in log.arrays.items()
        }
        header = {"format": FORMAT, "identity": self.identity, "code": code_hash(), "ticks": k,
                  "chunks": list(self._chunks), "columns": columns,
                  "notes": dict(notes or {})}  # fmt: skip
        buffer = io.BytesIO()
        buffer.write(MAGIC)
        pickle.dump(header, buffer, protocol=pickle.HIGHEST_PROTOCOL)
        SnapshotPickler(buffer, shared_objects(self.models), log.arrays).dump(run)
        return write_bytes_atomically(self.path, buffer.getvalue())

    def load(self) -> tuple[RallyRun, dict[str, Any]]:
        """The run saved last, to be continued, and its notes; chunks no checkpoint reads (a
        save cut short) are removed.

        Raises :class:`~experiments.setter.errors.CheckpointError` (one line: the file and the
        fix) if it is not a checkpoint, is cut short, was written for another ``identity`` or
        by other code (:func:`code_hash`), or its chunks are missing or damaged."""
        path = self.path
        header = read_header(path)
        if header["identity"] != self.identity:
            theirs, ours = header["identity"], self.identity
            differ = sorted(k for k in {*theirs, *ours} if theirs.get(k) != ours.get(k))
            shown = ", ".join(f"{k} {theirs.get(k)!r} (now {ours.get(k)!r})" for k in differ)
            raise CheckpointError(f"{path} is another run's ({shown}); delete it or run it again")
        if header["code"] != code_hash():
            raise CheckpointError(
                f"{path} was written by other code (hash {header['code']}, now {code_hash()}): "
                "it would not continue exactly; delete it and start again"
            )
        rows = _rows(self.folder, header)
        try:
            with path.open("rb") as stream:
                stream.read(len(MAGIC))
                pickle.load(stream)  # the header
                run = SnapshotUnpickler(stream, shared_objects(self.models), rows).load()
        except (OSError, EOFError, pickle.UnpicklingError, ValueError, TypeError,
                AttributeError, ImportError) as error:  # fmt: skip
            raise CheckpointError(f"{path} cannot be loaded ({error}); delete it") from None
        if not isinstance(run, RallyRun) or run.loop.k != header["ticks"]:
            raise CheckpointError(f"{path} does not hold a rally episode; delete it")
        self._chunks = [tuple(chunk) for chunk in header["chunks"]]
        kept = {name for _, _, name in self._chunks}
        for orphan in self.folder.glob("rows_*.npz"):
            if orphan.name not in kept:
                orphan.unlink()
        return run, dict(header.get("notes") or {})


def read_header(path: Path) -> dict[str, Any]:
    """The header of the checkpoint ``path`` (CheckpointError: not one, or cut short)."""
    try:
        with path.open("rb") as stream:
            if stream.read(len(MAGIC)) != MAGIC:
                raise CheckpointError(f"{path} is not an episode snapshot; delete it")
            header = pickle.load(stream)
    except (OSError, EOFError, pickle.UnpicklingError, ValueError, TypeError) as error:
        raise CheckpointError(f"{path} cannot be read ({error}); delete it") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not an episode snapshot of format {FORMAT}; delete it")
    return header


def _rows(folder: Path, header: dict[str, Any]) -> dict[str, np.ndarray]:
    """The log's columns rebuilt from the chunks and each column's row as allocated."""
    ticks, columns = int(header["ticks"]), header["columns"]
    rows = {}
    for name, (shape, dtype, rest) in columns.items():
        array = np.empty(shape, dtype=np.dtype(dtype))
        if rest is not None:
            array[ticks:] = rest
        rows[name] = array
    end = 0
    for first, last, name in header["chunks"]:
        if first != end:
            raise CheckpointError(f"{folder}: the chunks skip rows {end}-{first}; delete it")
        try:
            with np.load(folder / name) as chunk:
                for column, array in rows.items():
                    array[first:last] = chunk[column]
        except (OSError, KeyError, ValueError, EOFError) as error:
            raise CheckpointError(
                f"{folder / name} cannot be read ({error}); delete {folder}"
            ) from None
        end = last
    if end != ticks:
        raise CheckpointError(f"{folder}: the chunks end at row {end}, not {ticks}; delete it")
    return rows
