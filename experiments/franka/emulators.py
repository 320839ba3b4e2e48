"""Two FCI emulators (franka-sim) as servers on loopback, for the tests and ``make fci-sim``:
started as processes of the emulator's own venv (``make fci-venv``: ``.fci-venv/``), never
imported.

:class:`Emulator` runs ``experiments/franka/fci_server.py`` on one loopback address with both
kinds of enforcement on, its log in a file, and reads that log back: the limit violations it
saw (:meth:`~Emulator.violations`, ``motion limit violated: ...``) and the motions it aborted
(:meth:`~Emulator.aborts`, ``... -- aborting the motion``).

Each emulated arm stands where the setter's arm stands (:class:`Mount`): on the setter's table
(:data:`robots.dual_panda.TABLE_SIZE`), whose top is the arm's base plane, with the floor the
table's height below it. franka-sim on its own puts an infinite ground plane at the base, so
an arm reaching past the table's edge below its base plane (legitimate on the rig) hit that
plane with link 6 (measured: a 1.5 rad/s joint 2 stopped dead, joint 6 flung at 4.3 rad/s
against a -0.5 rad/s command, aborted on joint 6's velocity limit).
``python -m experiments.franka.emulators`` serves the pair until Ctrl-C (``make fci-sim``).
"""

from __future__ import annotations

import ipaddress
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.setter.errors import ScenarioError
from robots.dual_panda import LEFT_BASE, RIGHT_BASE, TABLE_CENTER, TABLE_SIZE

#: The project's root (the Makefile's folder).
ROOT = Path(__file__).resolve().parents[2]
#: The emulator's venv (``make fci-venv``).
FCI_VENV = ROOT / ".fci-venv"
#: The FR3 model ``make fci-venv`` unpacks (franky-sim's fr3.xml, its meshes as assets/).
FR3_MODEL = FCI_VENV / "franky-sim" / "franky_sim" / "assets" / "fr3.xml"
#: The launcher the venv's python runs.
SERVER = Path(__file__).with_name("fci_server.py")
#: The left and right emulators' addresses.
HOSTS = ("127.0.0.2", "127.0.0.3")
#: The log line of a server ready for a client.
READY = "Server ready for new client connection"
#: The log lines of a limit violation and of an abort.
VIOLATION, ABORT = "motion limit violated", "-- aborting the motion"


@dataclass(frozen=True)
class Mount:
    """What an emulated arm stands on, in its base frame (m): the ``table`` box (centre (3,),
    full sizes (3,)) and the ``floor`` plane's height."""

    table_center: tuple[float, float, float]
    table_size: tuple[float, float, float]
    floor: float

    @classmethod
    def of(cls, base: Sequence[float]) -> Mount:
        """The setter's table and floor seen from an arm whose base stands at ``base`` (3,)
        in the setter's world (the bases are not rotated)."""
        center = np.asarray(TABLE_CENTER, dtype=float) - np.asarray(base, dtype=float)
        floor = float(TABLE_CENTER[2] - TABLE_SIZE[2] / 2.0 - base[2])
        return cls(tuple(center.tolist()), tuple(float(x) for x in TABLE_SIZE), floor)  # type: ignore[arg-type]

    def model(self, source: Path, folder: Path) -> Path:
        """The FR3 model ``source`` with the table and the floor added (its meshes found where
        they are), as a file in ``folder`` (the server turns its own ground plane off)."""
        text = source.read_text()
        text = text.replace('meshdir="assets"', f'meshdir="{source.parent / "assets"}"', 1)
        half = " ".join(f"{x / 2.0:g}" for x in self.table_size)
        centre = " ".join(f"{x:g}" for x in self.table_center)
        mount = (
            f'<worldbody>\n        <geom name="mount_table" type="box" pos="{centre}" '
            f'size="{half}"/>\n        <geom name="mount_floor" type="plane" '
            f'pos="0 0 {self.floor:g}" size="0 0 0.05"/>'
        )
        if text.count("<worldbody>") != 1:
            raise ScenarioError(f"no single <worldbody> in the FR3 model {source}")
        path = folder / f"fr3_mounted_{abs(hash(self)):x}.xml"
        path.write_text(text.replace("<worldbody>", mount))
        return path


#: The left and right arms' mounts (the setter's bases: robots.dual_panda).
MOUNTS = (Mount.of(LEFT_BASE), Mount.of(RIGHT_BASE))


def fci_python() -> Path:
    """The emulator venv's python, or a clear error (``make fci-venv``)."""
    python = FCI_VENV / "bin" / "python"
    if not python.exists() or not FR3_MODEL.exists():
        raise ScenarioError(f"no FCI emulator in {FCI_VENV}: run `make fci-venv` first")
    return python


class Emulator:
    """One emulated FR3 on the loopback address ``host``, logging to ``log``."""

    def __init__(self, host: str, log: Path, mount: Mount | None = None) -> None:
        if not ipaddress.ip_address(host).is_loopback:
            raise ScenarioError(f"an emulator listens on loopback only, got {host}")
        self.host = host
        self.log = Path(log)
        self.mount = mount
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        """Start the server (returns at once: see :meth:`wait_ready`), on its :class:`Mount`
        (None: franka-sim's own ground plane at the base)."""
        self.log.parent.mkdir(parents=True, exist_ok=True)
        model = Path(os.environ.get("FR3_MJCF", str(FR3_MODEL)))
        command = [str(fci_python()), str(SERVER), "--host", self.host]
        if self.mount is not None:
            model = self.mount.model(model, self.log.parent)
            command.append("--mounted")
        environment = {**os.environ, "FR3_MJCF": str(model)}
        with self.log.open("wb") as log:
            self.process = subprocess.Popen(
                command, stdout=subprocess.DEVNULL, stderr=log, env=environment, cwd=ROOT,
            )  # fmt: skip

    def lines(self) -> list[str]:
        """The log so far."""
        return self.log.read_text(errors="replace").splitlines() if self.log.exists() else []

    def wait_ready(self, timeout: float = 60.0) -> None:
        """Until the server accepts clients (its physics loaded)."""
        deadline = time.monotonic() + timeout
        while not any(READY in line for line in self.lines()):
            if self.process is None or self.process.poll() is not None:
                tail = "\n".join(self.lines()[-5:])
                raise ScenarioError(f"the emulator on {self.host} ended before serving:\n{tail}")
            if time.monotonic() > deadline:
                raise ScenarioError(f"the emulator on {self.host} is not ready after {timeout} s")
            time.sleep(0.1)

    def violations(self, since: int = 0) -> list[str]:
        """The limit violations logged from line ``since`` on."""
        return [line for line in self.lines()[since:] if VIOLATION in line]

    def aborts(self, since: int = 0) -> list[str]:
        """The aborted motions logged from line ``since`` on."""
        return [line for line in self.lines()[since:] if ABORT in line]

    def kill(self) -> None:
        """End the server at once (SIGKILL: a robot gone)."""
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait(5.0)

    def stop(self, timeout: float = 20.0) -> None:
        """End the server (SIGTERM, then SIGKILL after ``timeout`` s)."""
        if self.process is None or self.process.poll() is not None:
            return
        self.process.terminate()
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()


def start_emulators(log_folder: Path, hosts: Sequence[str] = HOSTS) -> list[Emulator]:
    """Start one emulator per host (left, right), each on its arm's :data:`MOUNTS`, and wait
    until all serve."""
    emulators = [
        Emulator(host, Path(log_folder) / f"{host}.log", mount)
        for host, mount in zip(hosts, MOUNTS, strict=True)
    ]
    try:
        for emulator in emulators:
            emulator.start()
        for emulator in emulators:
            emulator.wait_ready()
    except BaseException:
        for emulator in emulators:
            emulator.stop()
        raise
    return emulators


def main() -> int:
    """Serve the pair on :data:`HOSTS` (logs in ``out/fci-sim/``) until Ctrl-C."""
    folder = ROOT / "out" / "fci-sim"
    try:
        emulators = start_emulators(folder)
    except ScenarioError as error:
        print(f"fci-sim: {error}", file=sys.stderr)
        return 2
    print(f"FCI emulators on {' and '.join(HOSTS)} (logs: {folder}); Ctrl-C stops them", flush=True)
    try:
        while all(e.process is not None and e.process.poll() is None for e in emulators):
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        for emulator in emulators:
            emulator.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
