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

**One servo** (:func:`track_setpoint`). In a joint velocity motion franka-sim's arm follows the
commanded velocity only (``tau = K_v (dq_c - dq)``), so whatever the servo cannot follow (its
torque limits, friction) stays as a position error for ever: here ``q`` drifted 20-30 mrad from
its own ``q_d`` within seconds (2 cm at the hand) and 0.24 rad on joint 6 after a saturation.
A Franka's joint impedance controller tracks the motion generator's integrated ``q_d``; the
launcher adds franka-sim's own position gain (``ARM_POSITION_KP``) on ``q_d - q``, within the
FR3's torque limits.

**The arm's mount** (``--mounted``). franka-sim puts an infinite ground plane at the arm's base;
the project's emulators (:mod:`experiments.franka.emulators`) give each arm the setter's table
and floor in its model instead, and this turns franka-sim's plane off.

**One clock** (:func:`lockstep`). franka-sim steps its physics in one thread, paced to the wall
clock, and streams states from another, on its own 1 kHz schedule: each state is 1 ms of the
robot's time and advances ``q_d`` by 1 ms of the command. On a loaded machine the two drift
apart (measured here: the stream at 260-540 Hz while the physics ran at 0.7-0.8x real time), so
the measured ``q`` moved 1.5-2.3 times as far as ``q_d`` and the robot's time said, and
franka-sim judged the command's velocity envelope at that ``q``. A real Control has one clock:
one control cycle, one state, 1 ms of motion. :func:`lockstep` makes the physics take one 1 ms
step per state sent while a client streams (franka-sim's own wall-clock pacing otherwise).
"""

from __future__ import annotations

import argparse
import ipaddress
import logging
import os
import signal
import sys
import threading
import time
from typing import Any


def main() -> int:
    """Parse ``--host`` (a loopback address), then serve until SIGTERM / SIGINT."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--host", required=True, help="a loopback address, e.g. 127.0.0.2")
    parser.add_argument(
        "--mounted", action="store_true",
        help="the model ($FR3_MJCF) brings the arm's own table and floor: franka-sim's ground "
        "plane at the base is turned off",
    )  # fmt: skip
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

    track_setpoint(server)
    lockstep(server, args.mounted)
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    server.start()  # blocks: MuJoCo steps in this thread until stop()
    return 0


def drop_ground(server: Any) -> None:
    """Turn off collisions with franka-sim's ground plane (the model has its own floor)."""
    import mujoco

    model = server.physics_sim.model
    ground = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "ground_plane")
    if ground < 0:
        raise SystemExit("franka-sim's model has no ground_plane geom")
    model.geom_contype[ground] = 0
    model.geom_conaffinity[ground] = 0


def track_setpoint(server: Any) -> None:
    """In a joint velocity motion, add franka-sim's own position gain on ``q_d - q`` to its
    velocity servo (module docstring: one servo), within the FR3's torque limits."""
    import numpy as np
    from franka_sim.control_modes import ControlMode
    from franka_sim.mujoco_franka_sim import ARM_POSITION_KP
    from franka_sim.sim_common import FR3_FORCE_LIMITS

    sim = server.physics_sim
    velocity_servo = sim.arm_control_torque

    def impedance() -> Any:
        tau = velocity_servo()
        if sim.control_mode != ControlMode.VELOCITY or not server.transmitting_state:
            return tau
        q_d = np.asarray(server.robot_state.state["q_d"], dtype=float)
        q = sim.data.qpos[sim.arm_qpos_adr]
        return np.clip(tau + ARM_POSITION_KP * (q_d - q), -FR3_FORCE_LIMITS, FR3_FORCE_LIMITS)

    sim.arm_control_torque = impedance


def lockstep(server: Any, mounted: bool = False) -> None:
    """Replace ``server``'s physics loop by one that takes one step per state the server has
    sent while it streams states (``transmitting_state``), and paces itself to the wall clock
    (franka-sim's own loop, without a viewer) otherwise (module docstring); ``mounted``: first
    :func:`drop_ground` (the model is compiled by then)."""
    import mujoco

    sim = server.physics_sim
    dt = sim.dt

    def step() -> None:
        sim._read_and_publish_state()
        sim._apply_control()
        mujoco.mj_step(sim.model, sim.data)

    def run_simulation() -> None:
        if mounted:
            drop_ground(server)
        sent, next_step = server.states_sent, time.perf_counter()
        while sim.running:
            if server.transmitting_state:
                now_sent = server.states_sent
                if now_sent < sent:  # a new session counts from 0
                    sent = now_sent
                if now_sent > sent:  # one step per state, behind by at most 20 (a stall)
                    sent = max(sent + 1, now_sent - 20)
                    step()
                    time.sleep(0)  # let the stream thread have the GIL
                else:
                    time.sleep(0.0001)
                next_step = time.perf_counter()
                continue
            sent = server.states_sent
            step()
            next_step += dt
            remaining = next_step - time.perf_counter()
            if remaining > 0:
                time.sleep(remaining)
            elif -remaining > dt:
                next_step = time.perf_counter()

    sim.run_simulation = run_simulation


if __name__ == "__main__":
    sys.exit(main())
