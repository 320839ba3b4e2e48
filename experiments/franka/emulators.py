"""Two FCI emulators (franka-sim) as servers on loopback, for the tests and ``make fci-sim``:
started as processes of the emulator's own venv (``make fci-venv``: ``.fci-venv/``), never
imported.

:class:`Emulator` runs ``experiments/franka/fci_server.py`` on one loopback address with both
kinds of enforcement on, its log in a file, and reads that log back: the limit violations it
saw (:meth:`~Emulator.violations`, ``motion limit violated: ...``) and the motions it aborted
(:meth:`~Emulator.aborts`, ``... -- aborting the motion``).
"""

from __future__ import annotations

import ipaddress
import os
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

from experiments.setter.errors import ScenarioError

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


def fci_python() -> Path:
    """The emulator venv's python, or a clear error (``make fci-venv``)."""
    python = FCI_VENV / "bin" / "python"
    if not python.exists() or not FR3_MODEL.exists():
        raise ScenarioError(f"no FCI emulator in {FCI_VENV}: run `make fci-venv` first")
    return python


class Emulator:
    """One emulated FR3 on the loopback address ``host``, logging to ``log``."""

    def __init__(self, host: str, log: Path) -> None:
        if not ipaddress.ip_address(host).is_loopback:
            raise ScenarioError(f"an emulator listens on loopback only, got {host}")
        self.host = host
        self.log = Path(log)
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        """Start the server (returns at once: see :meth:`wait_ready`)."""
        self.log.parent.mkdir(parents=True, exist_ok=True)
        environment = {**os.environ, "FR3_MJCF": os.environ.get("FR3_MJCF", str(FR3_MODEL))}
        with self.log.open("wb") as log:
            self.process = subprocess.Popen(
                [str(fci_python()), str(SERVER), "--host", self.host],
                stdout=subprocess.DEVNULL, stderr=log, env=environment, cwd=ROOT,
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
    """Start one emulator per host (left, right) and wait until all serve."""
    emulators = [Emulator(host, Path(log_folder) / f"{host}.log") for host in hosts]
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
