"""One FCI emulator (franka-sim's ``FrankaSimServer``) on one loopback address: a script run by
the emulator's own venv (``.fci-venv/bin/python experiments/franka/fci_server.py --host
127.0.0.2``), never imported by the project (franka-sim pins its own numpy and MuJoCo).

The server speaks libfranka's wire protocol (version 10: an FR3) with both kinds of enforcement
on: 20 lost cycles abort the motion (``communication_constraints_violation``) and a command that
breaks the FCI's position, velocity, acceleration, jerk or torque-rate limits aborts it with the
matching error. It logs every violation it sees as ``motion limit violated: ...`` and every
abort as ``... -- aborting the motion`` (stderr, which :mod:`experiments.franka.emulators`
sends to a file). The FR3 model comes from ``$FR3_MJCF`` (offline: ``make fci-venv`` puts one
in the venv); without it franka-sim would download one, so the script refuses to start.
SIGTERM and SIGINT stop the server cleanly.
"""

from __future__ import annotations

import argparse
import ipaddress
import logging
import os
import signal
import sys
import threading


def main() -> int:
    """Parse ``--host`` (a loopback address), then serve until SIGTERM / SIGINT."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--host", required=True, help="a loopback address, e.g. 127.0.0.2")
    args = parser.parse_args()
    if not ipaddress.ip_address(args.host).is_loopback:
        parser.error(f"--host must be a loopback address (127.0.0.0/8), got {args.host}")
    model = os.environ.get("FR3_MJCF")
    if not model or not os.path.isfile(model):
        parser.error(f"FR3_MJCF must name the FR3 MJCF file (make fci-venv), got {model!r}")
    logging.basicConfig(
        level=logging.INFO,
        stream=sys.stderr,
        format=f"%(asctime)s {args.host} %(name)s %(levelname)s %(message)s",
    )
    from franka_sim.franka_sim_server import FrankaSimServer

    server = FrankaSimServer(
        host=args.host,
        enable_gripper=False,
        enforce_comm_constraints=True,
        enforce_motion_limits=True,
    )

    def stop(signum: int, frame: object) -> None:
        threading.Thread(target=server.stop, daemon=True).start()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    server.start()  # blocks: MuJoCo steps in this thread until stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
