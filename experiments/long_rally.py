"""One long MuJoCo rally, resumable (issue 38): ``python -m experiments.long_rally``.

One seeded throw (``--seed``) set to an apex 0.6 m above each impact for ``--duration`` s
(default 2000 s, the 33 minutes of Ploeger et al.'s real robot record) in the endurance study's
MuJoCo world (:mod:`experiments.endurance`; ``--condition mismatch`` by default: the world's
restitution 0.75 against the setter's 0.8, 20 ms camera latency, 5% of the pictures dropped,
servo stiffness x0.8), with the camera (the belief finds the impacts from its frames), the
collision reflex on and Menagerie's joint armature and damping.

Every ``--checkpoint-every`` simulated seconds the whole episode under way is saved in
``--out``/checkpoint (:mod:`experiments.setter.studies.snapshot`: the setter, the belief, the
world, the log so far, the random generators); ``--resume`` continues from there exactly as if
it had never stopped, and Ctrl-C or SIGTERM ends the run with the last checkpoint kept. A
progress bar on stderr (``--no-progress``: none).

Outputs in ``--out``: ``summary.json`` (the command, the sets and their ratio to the sets a
rally of that length holds, the reflex, the internal force's p99 and slope, the apex errors,
the restitution estimate, the issue's bars: docs/outputs.md), ``row.csv`` (the endurance study's
row of the episode), ``summary.md`` and ``internal_force.png``; ``log.npz`` (the episode's time
series) with ``--keep-log``. The checkpoint is removed once they are written.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from experiments.cli import OUT, OneLineParser, check_duration, check_outputs, natural
from experiments.mujoco.endurance_job import (
    CONDITIONS,
    EnduranceJob,
    endurance_row,
    start_endurance_episode,
)
from experiments.mujoco.long_results import long_rally_summary, write_long_rally
from experiments.setter.act.setter import SetterSettings
from experiments.setter.errors import CheckpointError
from experiments.setter.rally_episode import RallyRun
from experiments.setter.studies.checkpoint import terminate_as_interrupt
from experiments.setter.studies.snapshot import Checkpoints
from experiments.setter.studies.sweep import SetterModels, setter_models

#: The progress bar advances every this many simulated seconds.
PROGRESS_STEP = 1.0


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.long_rally",
        description="One long MuJoCo rally with the camera, the reflex and the endurance "
        "study's mismatch, checkpointed (--resume continues it exactly). Writes summary.json, "
        "row.csv, summary.md and internal_force.png into --out.",
    )
    parser.add_argument("--duration", type=float, default=2000.0, help="simulated s")
    parser.add_argument("--seed", type=natural, default=0, help="the throw's and camera's seed")
    parser.add_argument("--condition", choices=sorted(CONDITIONS), default="mismatch",
                        help="the endurance study's world")  # fmt: skip
    parser.add_argument("--checkpoint-every", type=float, default=60.0,
                        help="simulated s between checkpoints")  # fmt: skip
    parser.add_argument("--out", type=Path, default=OUT / "endurance" / "long", help="folder")
    parser.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    parser.add_argument("--keep-log", action="store_true", help="also write log.npz")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse bad values before anything runs (one line, status 2)."""
    check_duration(parser, args.duration, SetterSettings.dt)
    if not args.checkpoint_every > 0:
        parser.error(f"--checkpoint-every must be > 0 s, got {args.checkpoint_every}")
    check_outputs(parser, folders=[("--out", args.out)])


def identity(args: argparse.Namespace) -> dict[str, Any]:
    """What names the run in its checkpoint: another run's checkpoint is refused."""
    return {"condition": args.condition, "seed": args.seed, "duration": float(args.duration)}


def command(argv: Sequence[str]) -> str:
    """The command line that made the outputs (``--resume`` and ``--no-progress`` left out)."""
    kept = [word for word in argv if word not in ("--resume", "--no-progress")]
    return shlex.join(["python", "-m", "experiments.long_rally", *kept])


def start(args: argparse.Namespace, checkpoints: Checkpoints) -> tuple[RallyRun, int]:
    """The run from its checkpoint (``--resume`` and one there) or from the start (any
    checkpoint removed), and how many times it was started before."""
    if args.resume and checkpoints.exists:
        run, notes = checkpoints.load()
        return run, int(notes.get("starts", 1))
    checkpoints.clear()
    job = EnduranceJob(args.condition, args.seed, float(args.duration))
    return start_endurance_episode(job, checkpoints.models), 0


def run_rally(args: argparse.Namespace, models: SetterModels) -> tuple[RallyRun, int]:
    """Run (or continue) the rally to its end, checkpointing; the run and its starts."""
    checkpoints = Checkpoints(args.out / "checkpoint", identity(args), models)
    run, starts = start(args, checkpoints)
    notes = {"starts": starts + 1}
    loop, dt = run.loop, run.log.settings.dt
    every = max(1, round(args.checkpoint_every / dt))
    step = max(1, round(PROGRESS_STEP / dt))
    bar = _progress(args, loop.n_ticks * dt, loop.k * dt)
    saved = loop.k
    with terminate_as_interrupt() as came:
        try:
            while not loop.over:
                loop.run(min(loop.k + step, saved + every))
                if bar is not None:
                    bar.update(loop.k * dt - bar.n)
                if loop.k >= saved + every and not loop.over:
                    checkpoints.save(run, notes)
                    saved = loop.k
        except KeyboardInterrupt:
            if bar is not None:
                bar.close()  # before the line, which stays the last one
            number = came[0] if came else signal.SIGINT
            kept = (f"the checkpoint at {saved * dt:g} s is kept in {checkpoints.folder}; "
                    "--resume continues from it") if saved else "no checkpoint yet"  # fmt: skip
            print(f"interrupted by {signal.Signals(number).name} at {loop.k * dt:g} s: {kept}",
                  file=sys.stderr, flush=True)  # fmt: skip
            raise SystemExit(128 + int(number)) from None
        finally:
            if bar is not None:
                bar.close()
    return run, starts + 1


def _progress(args: argparse.Namespace, total: float, done: float) -> Any:
    if args.no_progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="sim s", desc=f"long rally -> {args.out}",
                file=sys.stderr, bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s "
                "[{elapsed}<{remaining}]")  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    check_arguments(parser, args)
    args.out.mkdir(parents=True, exist_ok=True)
    models = setter_models()
    try:
        run, starts = run_rally(args, models)
    except CheckpointError as error:
        parser.error(str(error))
    job = EnduranceJob(args.condition, args.seed, float(args.duration))
    log = run.finish()
    row = endurance_row(job, log)
    summary = long_rally_summary(job, log, row, command(argv), starts)
    write_long_rally(args.out, row, summary, log if args.keep_log else None)
    shutil.rmtree(args.out / "checkpoint", ignore_errors=True)
    print(json.dumps({key: summary[key] for key in ("sets", "sets_ratio", "kept", "ended")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
