"""The ``pkm-gym`` command line."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

import pkm_gym  # noqa: F401  (sets the headless GL default before mujoco loads)
from pkm_gym.robots import ROBOTS

if TYPE_CHECKING:
    from pkm_gym.benchmarks.harness.suites import Suite
    from pkm_gym.controllers.learning.training import TrainResult

CAMERAS = ("eye_to_hand", "eye_in_hand", "fixed_cam", "wrist_cam")  # the MJCF names too
#: The help of a video's ``--fps``: the rate without it, and that a rate given wins. The
#: numbers are ``pkm_gym.video``'s and the envs' render_fps (a test checks they agree);
#: importing them here would load OpenCV and MuJoCo for every command.
FPS_HELP = (
    "frames per second, kept as given; without it, the env's 20, except that an episode "
    "too short to fill 2.5 s at 20 fps is slowed to fill it (4 fps at the slowest); the "
    "first frame is held 0.5 s and the last at least 1 s, so that the video lasts at "
    "least 4 s"
)


def _one_line(text: str) -> str:
    return " ".join(text.split())


DESCRIPTION = (
    "pkm-gym: environments, controllers and benchmarks of uncalibrated vision-based "
    "control of robot arms. Each command has its own --help."
)


def _shown_default(value: object) -> str | None:
    """``value`` as ``--help`` shows it after ``default:``, or None to show nothing (no
    value, or a flag that is off)."""
    if value is None or value is False or value == "" or value is argparse.SUPPRESS:
        return None
    if isinstance(value, tuple | list):
        return " ".join(str(item) for item in value)
    return str(value)


class _HelpFormatter(argparse.HelpFormatter):
    """argparse's help with each option's default (where it has one and its help does not
    already say it) and no reST markup."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = (action.help or "").replace("``", "")
        shown = _shown_default(action.default)
        if action.option_strings and shown is not None and "default" not in text:
            text += f" (default: {shown.replace('%', '%%')})"
        return text


class _Parser(argparse.ArgumentParser):
    """argparse whose error is one line, ``pkm-gym bench: error: ...``, followed by the
    usage of the command that failed to parse (status 2)."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> NoReturn:
        self.usage_error(_one_line(message))

    def usage_error(self, message: str) -> NoReturn:
        """Exit with status 2: ``message`` as this command's error line, then its usage."""
        self.exit(2, f"{self.prog}: error: {message}\n{self.format_usage()}")


def _at_least_one(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _number(text: str, low: float, above: bool) -> float:
    """``text`` as a finite number above ``low`` (``above``) or at least ``low``."""
    bound = f"> {low:g}" if above else f">= {low:g}"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number {bound}, got {text!r}") from None
    if not math.isfinite(value) or value < low or (above and value == low):
        raise argparse.ArgumentTypeError(f"must be a finite number {bound}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number(text, 0.0, above=True)


def _non_negative(text: str) -> float:
    return _number(text, 0.0, above=False)


def _seed_text(text: str) -> str:
    """``text`` as given, once it parses as seeds (``suites.parse_seeds``)."""
    from pkm_gym.benchmarks.harness.suites import parse_seeds

    try:
        parse_seeds(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def _env_kwargs_text(text: str) -> str:
    """``text`` as given, once it parses as a JSON object."""
    from pkm_gym.nesting import loads_json

    try:
        kwargs = loads_json(text, "the JSON") if text else {}
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not valid JSON: {error}") from None
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    if not isinstance(kwargs, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object, got {text!r}")
    return text


def _json_object(text: str) -> dict:
    """``text`` parsed, once it is a JSON object."""
    from pkm_gym.nesting import loads_json

    return loads_json(_env_kwargs_text(text), "the JSON") if text else {}


def _no_file_above(path: Path) -> Path:
    """``path``, once no file stands where one of its folders would be."""
    for folder in path.parents:
        if folder.exists():
            if not folder.is_dir():
                raise argparse.ArgumentTypeError(f"{folder} is a file, not a folder")
            break
    return path


def _output_folder(text: str) -> Path:
    """A folder to write into, which need not exist; no file in the way."""
    path = Path(text).expanduser()
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a file, not a folder")
    return _no_file_above(path)


def _output_file(text: str) -> Path:
    """A file to write, whose folders need not exist; no folder or file in the way."""
    path = Path(text).expanduser()
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    return _no_file_above(path)


def _claim_output(path: Path, option: str, force: bool, folder: bool, run: bool = False) -> None:
    """The rule of every command that writes: ``path`` (given as ``option``) is a new
    file or folder, an empty folder, or, with ``force``, one that holds something; its
    missing folders are then created (``folder``: ``path`` is a folder). ValueError in
    one wording otherwise, before anything is written; ``run``: a bench folder holding
    a run, which ``--resume`` finishes."""
    if not force and path.is_file():
        raise ValueError(f"{option} {path} exists: give a new file, or --force to replace it")
    if not force and path.is_dir() and any(path.iterdir()):
        resume = f"--resume {path} to finish its run, " if run else ""
        raise ValueError(
            f"{option} {path} is not empty: give a new or empty folder, {resume}"
            "or --force to write over it"
        )
    (path if folder else path.parent).mkdir(parents=True, exist_ok=True)


def _count(number: int, noun: str) -> str:
    """``"1 episode"``, ``"2 episodes"``: ``number`` and ``noun``, plural unless one."""
    return f"{number} {noun}" if number == 1 else f"{number} {noun}s"


def _parse_q(text: str) -> np.ndarray:
    try:
        return np.radians([float(v) for v in text.split(",")])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--q wants comma-separated joint angles in degrees, got {text!r}"
        ) from None


def _arm_text(text: str) -> str | None:
    """``--arm``: None for dry-run, else the host of ``ur:HOST``."""
    if text == "dry-run":
        return None
    if not text.startswith("ur:"):
        raise argparse.ArgumentTypeError(f"--arm is dry-run or ur:HOST, got {text!r}")
    if not text[3:]:
        raise argparse.ArgumentTypeError("--arm ur:HOST needs the UR controller's host")
    return text[3:]


def _render_model(args: argparse.Namespace) -> int:
    from pkm_gym.model_view import render_model_view

    _claim_output(args.out, "--out", args.force, folder=False)
    summary = render_model_view(args.robot, args.camera, args.out, args.q, args.size, args.seed)
    print(summary)
    return 0


DEFAULT_CONTROLLERS = "pkm,pkm[law=gradient],broyden,ibvs-exact,ibvs-goal"


def _demo(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.media.demo import describe, run_demo

    _claim_output(args.out, "--out", args.force, folder=True)
    record = run_demo(args.out, args.seed, args.gif, fps=args.fps)
    print(describe(record, args.out))
    return 0


def _suites(args: argparse.Namespace, resume: Path | None) -> list:
    """The suites named on the command line, or those of the run being resumed; with
    ``--controllers`` replacing each suite's common controllers."""
    from dataclasses import replace

    from pkm_gym.benchmarks.harness.episode import split_controller_list
    from pkm_gym.benchmarks.harness.run_folder import run_suites
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite, get_suite

    if args.suite is not None and args.env is not None:
        raise ValueError("give either --suite NAME or --env ID (with --seeds), not both")
    if args.env is None and (args.env_kwargs or args.seeds):
        raise ValueError("--env-kwargs and --seeds go with --env, not --suite")
    if args.suite is not None:
        suites = get_suite(args.suite)
    elif args.env is not None:
        default = tuple(split_controller_list(DEFAULT_CONTROLLERS))
        suites = [ad_hoc_suite(args.env, args.env_kwargs, args.seeds or "0-9", default)]
    elif resume is not None:
        suites = run_suites(resume)
    else:
        raise ValueError("give --suite NAME, --env ID (with --seeds) or --resume DIR")
    if args.controllers is None:
        return suites
    specs = tuple(split_controller_list(args.controllers))
    if not specs:
        raise ValueError("--controllers is empty")
    return [replace(suite, controllers=specs) for suite in suites]


def _servo(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.analysis.report import summarise
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.benchmarks.servo.session import dry_run_arm, simulated_session

    if (args.camera is None) == (args.env is None):
        raise ValueError("give --camera (a real camera with a dry-run arm) or --env (simulated)")
    if args.env is not None and args.arm is not None:
        raise ValueError("--arm ur:HOST drives a real arm, seen by --camera: not with --env")
    if args.steps < 1 or args.success_px <= 0:
        raise ValueError("need --steps >= 1 and --success-px > 0")
    if args.env is not None:
        suite = ad_hoc_suite(args.env, args.env_kwargs or "", args.seeds or "0-9")
        _claim_output(args.out, "--out", args.force, folder=True)
        records = simulated_session(suite, args.controller, args.out, args.steps, not args.quiet)
        (row,) = summarise(records)
        print(
            f"{_count(row['episodes'], 'episode')} of {args.controller}: "
            f"{row['success_rate']:.0%} solved; records in {args.out / 'episodes.jsonl'}"
        )
    else:
        if args.goal is None:
            raise ValueError("--camera needs --goal, an image of the markers at the goal")
        if args.arm is not None:
            return _servo_ur(args)
        arm = dry_run_arm(args.robot or "puma560", args.joints, args.q, args.max_step)
        _claim_output(args.out, "--out", args.force, folder=True)
        _camera_episode(args, arm)
        print(
            f"1 episode of {args.controller} on {args.camera}: the arm did not move: frames "
            f"only; the dry-run arm was sent {_count(len(arm.commands), 'command')} (rad, "
            f"in the record); records in {args.out / 'episodes.jsonl'}"
        )
    return 0


def _camera_episode(args: argparse.Namespace, arm: Any) -> dict[str, Any]:
    """``servo --camera``'s one episode on ``arm`` (``hardware.session.camera_session``
    with the command's options); its record."""
    from pkm_gym.benchmarks.servo.session import camera_session

    return camera_session(
        args.controller,
        args.camera,
        args.goal,
        arm,
        args.markers,
        args.out,
        args.steps,
        args.success_px,
        args.window,
    )


def _servo_ur(args: argparse.Namespace) -> int:
    """``servo --camera --arm ur:HOST``: one episode on a UR through ur-rtde; status 1
    when the arm stopped (a protective stop, a lost connection, ...)."""
    from pkm_gym.hardware import ur_rtde

    if args.robot not in (None, "ur5e") or args.q is not None:
        raise ValueError(
            "--arm ur:HOST takes the UR5e's limits and the arm's own angles: "
            "no --robot other than ur5e, no --q"
        )
    if not (np.isfinite(args.span) and args.span > 0):
        raise ValueError(f"--span must be a positive angle in degrees, got {args.span}")
    speed = ur_rtde.DEFAULT_SPEED if args.speed is None else args.speed
    acceleration = ur_rtde.DEFAULT_ACCELERATION if args.acceleration is None else args.acceleration
    ur_rtde.check_motion(args.joints, args.max_step, speed, acceleration)
    _claim_output(args.out, "--out", args.force, folder=True)
    arm = ur_rtde.connect(
        args.arm, args.joints, args.max_step, speed, acceleration, np.radians(args.span)
    )
    try:
        record = _camera_episode(args, arm)
    finally:
        arm.close()
    outcome = "solved" if record["success"] else record["failure"]
    print(
        f"1 episode of {args.controller} on {args.camera} with the UR at {args.arm}: "
        f"{outcome} after {_count(record['iterations'], 'step')}; records in "
        f"{args.out / 'episodes.jsonl'}"
    )
    if record["arm_stop"] is None:
        return 0
    print(
        f"the arm stopped ({record['failure']}: {record['arm_stop']['detail']}) and was sent "
        "nothing more: clear the stop on the teach pendant before another run",
        file=sys.stderr,
    )
    return 1


def _replay(args: argparse.Namespace) -> int:
    """Replay each record and check its outcome fields: status 1 when an action of an
    episode's own controller differs, an outcome field contradicts its log, or an
    episode cannot be replayed (unless ``--allow-skip``)."""
    from pkm_gym.benchmarks.harness.episode import parse_controller
    from pkm_gym.benchmarks.harness.replay import replay_records
    from pkm_gym.benchmarks.records import EPISODES, read_records

    path = args.episodes / EPISODES if args.episodes.is_dir() else args.episodes
    if not path.is_file():
        raise ValueError(f"no episodes file at {path}")
    if args.controller is not None:
        parse_controller(args.controller)  # a bad spec is a usage error, not a skip
    records = read_records(path)
    if not records:
        raise ValueError(f"{path} holds no records")
    replayed = differing = contradicted = skipped = 0
    for result in replay_records(records[: args.limit], args.controller):
        if isinstance(result, str):
            print(result)
            skipped += 1
            continue
        replayed += 1
        differing += not result.same
        contradicted += bool(result.outcome)
        key = f"{result.suite} / seed {result.seed} / {result.controller}"
        first = "" if result.same else f", first differs at step {result.first_difference}"
        print(f"{key}: {result.identical}/{result.steps} actions identical{first}")
        for difference in result.outcome:
            print(f"{key}: the record's {difference}")
    print(
        f"{_count(replayed, 'episode')} replayed, {replayed - differing} with every action "
        f"identical, {replayed - contradicted} with the outcome its log gives; {skipped} skipped"
    )
    failed = (differing and args.controller is None) or contradicted
    return 1 if failed or (skipped and not args.allow_skip) else 0


def _bench_folder(args: argparse.Namespace, default: Path | None) -> tuple[Path, bool]:
    """The run folder and whether to resume it: ``--resume DIR``, or ``--out DIR`` (or
    the preferences' folder) with a bare ``--resume``."""
    resume = args.resume if isinstance(args.resume, Path) else None
    if resume is not None and args.out is not None and args.out != resume:
        raise ValueError("--out and --resume name different folders")
    folder = resume or args.out or default
    if folder is None:
        raise ValueError("give --out DIR (or out in the [bench] table of pkm-gym.toml)")
    return folder, args.resume is not None


def _trusting(suite: Suite) -> Suite:
    """``suite`` with its stable-baselines3 models given by path allowed to unpickle."""
    from dataclasses import replace

    from pkm_gym.benchmarks.harness.episode import trusted

    return replace(
        suite,
        controllers=tuple(map(trusted, suite.controllers)),
        extra_controllers=tuple(map(trusted, suite.extra_controllers)),
    )


def _skip_exit_collection() -> None:
    """Freeze what is alive when the interpreter exits (``gc.freeze``), so that its last
    collections skip it: half a second of a bench run's exit on a loaded 2-core machine."""
    import atexit
    import gc

    atexit.unregister(gc.freeze)
    atexit.register(gc.freeze)


def _bench(args: argparse.Namespace) -> int:
    import os
    import signal

    from pkm_gym.benchmarks.harness.local_pool import start_fork_server
    from pkm_gym.benchmarks.harness.preferences import load_preferences
    from pkm_gym.benchmarks.harness.run_folder import holds_run

    _skip_exit_collection()
    if args.rerun is not None:
        _claim_rerun(args.rerun, args.force, "pkm-gym bench --rerun")
    preferences = load_preferences(args.config)
    folder, resume = _bench_folder(args, preferences.out)
    if not resume and holds_run(folder):  # a user's own folder is refused by bench itself
        _claim_output(folder, "--out", args.force, folder=True, run=True)
    backend = args.backend or preferences.backend or "local"
    if backend == "local" and (args.workers or preferences.workers or os.cpu_count() or 1) > 1:
        start_fork_server()  # the workers' imports, beside this process's own below
    from pkm_gym.benchmarks.harness.harness import BACKENDS
    from pkm_gym.benchmarks.harness.session import bench

    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    address = args.address or preferences.address
    if address is not None and backend != "ray":
        raise ValueError("--address goes with --backend ray")
    if backend == "ray":
        from pkm_gym.benchmarks.harness.ray_backend import import_ray

        import_ray()
    suites = _without_missing_policies(_suites(args, folder if resume else None))
    if args.trust_model:
        suites = [_trusting(suite) for suite in suites]
    result = bench(
        folder,
        suites,
        resume=resume,
        force=args.force,
        workers=args.workers or preferences.workers,
        backend=backend,
        address=address,
        progress=not args.quiet,
        batch_policies=args.batch_policies,
    )
    if result.stopped_by is not None:
        print(
            f"stopped by {signal.Signals(result.stopped_by).name}: {result.recorded} of "
            f"{_count(result.planned, 'episode')} recorded in {folder}; resume with: "
            f"pkm-gym bench --resume {shlex.quote(str(folder))}",
            file=sys.stderr,
        )
        return 128 + result.stopped_by
    print((folder / "summary.md").read_text(), end="")
    recovered = f" ({result.recovered} recorded before)" if result.recovered else ""
    print(f"{_count(result.ran, 'episode')} in {result.wall_s:.0f} s{recovered}; wrote {folder}")
    if args.rerun is not None:
        from pkm_gym.benchmarks.records import EPISODES, read_records
        from pkm_gym.viewer.recording import record_episodes

        names = {suite.name for suite in suites}
        records = [r for r in read_records(folder / EPISODES) if r["suite"] in names]
        print(f"wrote {args.rerun} ({_count(record_episodes(records, args.rerun), 'episode')})")
    return 0


def _claim_rerun(path: Path, force: bool, command: str) -> None:
    """A Rerun recording to write at ``path``: the rerun extra installed, a ``.rrd``
    name, the output rule of every command (``_claim_output``)."""
    from pkm_gym.extras import require_extra

    require_extra("rerun", command)
    if path.suffix != ".rrd":
        raise ValueError(f"--rerun must name a .rrd file, got {path}")
    _claim_output(path, "--rerun", force, folder=False)


def _report(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.analysis.report import write_report
    from pkm_gym.benchmarks.records import EPISODES, read_records

    _skip_exit_collection()
    path = args.folder / EPISODES
    if not path.is_file():
        raise ValueError(f"{args.folder} holds no {EPISODES}")
    records = read_records(path)
    if not records:
        raise ValueError(f"{path} holds no records yet")
    write_report(records, args.folder)
    print((args.folder / "summary.md").read_text(), end="")
    print(f"{_count(len(records), 'episode')}; wrote the report in {args.folder}")
    return 0


def _train_summary(result: TrainResult) -> dict[str, Any]:
    """``train``'s ``TrainResult`` as JSON values (paths as text, numbers as numbers),
    with the controller that runs the policy and the files it loads (``sb3:FOLDER``
    reads those, never the pickle-based model.zip)."""
    from pkm_gym.controllers.models.policy_files import (
        DESCRIPTION_FILE,
        NORMALIZER_FILE,
        WEIGHTS_FILE,
    )

    summary = {
        key: str(value) if isinstance(value, Path) else value for key, value in vars(result).items()
    }
    loaded = [result.folder / name for name in (DESCRIPTION_FILE, WEIGHTS_FILE, NORMALIZER_FILE)]
    summary["controller"] = f"sb3:{result.folder}"
    summary["controller_files"] = [str(path) for path in loaded if path.is_file()]
    return summary


#: The lock a training run holds on its --out folder while it runs (it writes its files
#: at the end, so the folder alone would not stop a second run into it).
TRAIN_LOCK = "train.lock"
#: ``--checkpoint-every``'s default, env steps: ``controllers.checkpoints.DEFAULT_EVERY``
#: (a test checks they agree; importing it here would load torch for every command).
CHECKPOINT_EVERY = 100_000


#: The trainers that checkpoint at boundaries of their own loop, which
#: ``--checkpoint-every`` counts (DAgger's iterations, the learned Jacobian's epochs;
#: default: every one), by ``checkpoint.json``'s ``trainer``; the others count env steps.
BOUNDARY_TRAINERS = frozenset({"imitation", "jacobian"})


def _checkpoint_every(given: int | None, trainer: str) -> int:
    """``--checkpoint-every`` as given, or its default for ``trainer``."""
    if given is not None:
        return given
    return 1 if trainer in BOUNDARY_TRAINERS else CHECKPOINT_EVERY


#: The options a resumed run takes from its checkpoint's ``run``, by its key there.
RESUMED_OPTIONS = (
    ("--algo", "algo"),
    ("--env", "env_id"),
    ("--env-kwargs", "env_kwargs"),
    ("--seed", "seed"),
    ("--num-envs", "num_envs"),
)


def _train(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.harness.run_folder import run_lock
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.controllers.learning.state.checkpoints import has_checkpoint

    if args.dataset is not None:
        return _train_from_dataset(args)
    if args.resume is not None:
        return _resume_training(args)
    given = {"--algo": args.algo, "--env": args.env, "--steps": args.steps, "--out": args.out}
    missing = [option for option, value in given.items() if value is None]
    if missing:  # a usage error, as argparse gives one: these are required without --resume
        args.train_parser.usage_error(
            f"the following arguments are required: {', '.join(missing)} (or --resume DIR)"
        )
    args.seed = 0 if args.seed is None else args.seed
    args.num_envs = 1 if args.num_envs is None else args.num_envs
    trainer = {"dagger": "imitation", "bc": "imitation"}.get(args.algo, args.algo)
    args.checkpoint_every = _checkpoint_every(args.checkpoint_every, trainer)
    suite = ad_hoc_suite(args.env, args.env_kwargs or "", "0")
    _claim_output(args.out, "--out", args.force, folder=True, run=has_checkpoint(args.out))
    with run_lock(args.out, TRAIN_LOCK, "pkm-gym train"):
        return _train_locked(args, suite)


def _train_locked(args: argparse.Namespace, suite: Suite) -> int:
    """``train`` once its folder is held: the algorithm's trainer."""
    if args.algo in ("dagger", "bc", "jacobian") and (args.hp is not None or args.utd is not None):
        raise ValueError(f"--hp and --utd go with sac, ppo and sbx-*, not --algo {args.algo}")
    if args.algo in ("dagger", "bc"):
        return _imitate(args, suite.env_id, suite.env_kwargs)
    if args.algo == "jacobian":
        return _teach_jacobian(args, suite.env_id, suite.env_kwargs)
    from pkm_gym.controllers.learning.training import train, utd_overrides

    overrides = dict(args.hp or {})
    if args.utd is not None:
        overrides |= utd_overrides(args.algo, args.utd, args.num_envs, overrides)
    result = train(
        args.algo,
        suite.env_id,
        suite.env_kwargs,
        args.steps,
        args.out,
        seed=args.seed,
        max_wall_s=args.max_wall_s,
        progress=not args.quiet,
        overrides=overrides,
        num_envs=args.num_envs,
        command="pkm-gym " + shlex.join(sys.argv[1:]),
        checkpoint_every=args.checkpoint_every,
    )
    return _trained(result)


def _trained(result: TrainResult) -> int:
    """Print a run's summary; a run stopped by a signal says how to resume it (status
    128 + the signal's number, as the shell gives a process it stopped)."""
    import signal

    print(json.dumps(_train_summary(result), indent=2))
    if result.stopped_by is None:
        return 0
    print(
        f"stopped by {signal.Signals(result.stopped_by).name} at {result.steps_done} env "
        f"steps, checkpointed; resume with: pkm-gym train --resume "
        f"{shlex.quote(str(result.folder))}",
        file=sys.stderr,
    )
    return 128 + result.stopped_by


def _train_from_dataset(args: argparse.Namespace) -> int:
    """``train --algo bc --dataset NAME``: behaviour cloning from a Minari dataset of
    ``pkm-gym dataset`` (controllers/learning/offline.py), ``--steps`` minibatches."""
    from pkm_gym.benchmarks.harness.run_folder import run_lock
    from pkm_gym.controllers.learning.offline import clone_dataset

    if args.algo != "bc":
        raise ValueError(
            "--dataset goes with --algo bc (DAgger labels the states its student drives "
            "into, which a dataset does not hold)"
        )
    options = {"--env": args.env, "--env-kwargs": args.env_kwargs, "--num-envs": args.num_envs}
    options |= {"--resume": args.resume, "--max-wall-s": args.max_wall_s}
    options |= {"--hp": args.hp, "--utd": args.utd}
    given = [option for option, value in options.items() if value not in (None, "")]
    if given:
        raise ValueError(f"{given[0]} does not go with --dataset: the dataset names its env")
    if args.out is None:
        args.train_parser.usage_error("the following arguments are required: --out")
    _claim_output(args.out, "--out", args.force, folder=True)
    with run_lock(args.out, TRAIN_LOCK, "pkm-gym train"):
        command = "pkm-gym " + shlex.join(sys.argv[1:])
        seed = 0 if args.seed is None else args.seed
        record = clone_dataset(args.dataset, args.out, args.steps, seed=seed, command=command)
    print(json.dumps({"out": str(args.out), **record["final_eval"]}, indent=2))
    return 0


def _dataset(args: argparse.Namespace) -> int:
    """``dataset``: a controller's episodes on one suite as a Minari dataset
    (benchmarks/learning/dataset.py)."""
    import signal

    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite, get_suite
    from pkm_gym.benchmarks.learning.dataset import pick_suite, write_dataset
    from pkm_gym.controllers.learning.datasets import datasets_root

    if (args.suite is None) == (args.env is None):
        raise ValueError("give --suite NAME (a suite file) or --env ID (with --seeds)")
    if args.env is None and (args.env_kwargs or args.seeds):
        raise ValueError("--env-kwargs and --seeds go with --env, not --suite")
    if args.suite is not None:
        suite = pick_suite(get_suite(args.suite), args.suite_name, args.suite)
    else:
        suite = ad_hoc_suite(args.env, args.env_kwargs, args.seeds or "0-9")
    result = write_dataset(
        suite, args.controller, args.out, args.force, args.resume, progress=not args.quiet
    )
    if result.stopped_by is not None:
        again = [arg for arg in sys.argv[1:] if arg not in ("--force", "--resume")]
        print(
            f"stopped by {signal.Signals(result.stopped_by).name}: {result.recorded} of "
            f"{_count(result.planned, 'episode')} in {args.out} ({result.folder}), each "
            f"finished one kept; finish with: pkm-gym {shlex.join(again)} --resume",
            file=sys.stderr,
        )
        return 128 + result.stopped_by
    recovered = f" ({result.recovered} there before)" if result.recovered else ""
    print(
        f"{_count(result.written, 'episode')} ({result.steps} env steps) of {args.controller} "
        f"on {suite.name!r} in {result.wall_s:.0f} s{recovered}; wrote {args.out} in "
        f"{result.folder}: minari.load_dataset({args.out!r}) with MINARI_DATASETS_PATH="
        f"{datasets_root()}"
    )
    return 0


def _resume_training(args: argparse.Namespace) -> int:
    """``train --resume DIR``: the run in DIR from its checkpoint, with its own options;
    those given again must be the checkpoint's."""
    from pkm_gym.benchmarks.harness.run_folder import run_lock
    from pkm_gym.controllers.learning.state.checkpoints import read_record
    from pkm_gym.controllers.learning.training import TRAINER, resume

    folder = args.resume
    if args.out is not None and args.out.resolve() != folder.resolve():
        raise ValueError("--resume continues the run in its own folder: leave out --out")
    if args.force:
        raise ValueError("--resume keeps the run it continues: leave out --force")
    if args.hp is not None or args.utd is not None:
        raise ValueError(
            "--resume trains with the run's own hyperparameters: leave out --hp and --utd"
        )
    if not folder.is_dir():
        raise ValueError(f"--resume {folder}: no such folder")
    with run_lock(folder, TRAIN_LOCK, "pkm-gym train"):
        record = read_record(folder)
        run = record.get("run", {})
        for option, key in RESUMED_OPTIONS:
            shown = getattr(args, option[2:].replace("-", "_"))
            value = json.loads(shown) if option == "--env-kwargs" and shown else shown
            if value not in (None, "") and value != run.get(key):
                raise ValueError(
                    f"{option} {shown}: the run in {folder} has {run.get(key)!r}; leave it "
                    "out to resume that run"
                )
        trainer = record.get("trainer")
        args.checkpoint_every = _checkpoint_every(args.checkpoint_every, trainer)
        if trainer == "imitation":
            return _resume_imitation(args, folder, run)
        if trainer == "jacobian":
            return _resume_jacobian(args, folder, run)
        if trainer != TRAINER:
            raise ValueError(f"{folder} holds a checkpoint of {trainer!r}")
        result = resume(
            folder,
            steps=args.steps,
            max_wall_s=args.max_wall_s,
            progress=not args.quiet,
            command="pkm-gym " + shlex.join(sys.argv[1:]),
            checkpoint_every=args.checkpoint_every,
        )
    return _trained(result)


def _teach_jacobian(args: argparse.Namespace, env_id: str, env_kwargs: dict) -> int:
    """A learned Jacobian (controllers/learning/jacobian_training.py) from ``--steps`` random moves
    of ``--num-envs`` arms (default 1024)."""
    from pkm_gym.controllers.learning.jacobian_training import JacobianConfig, teach_jacobian

    arms = args.num_envs if args.num_envs > 1 else JacobianConfig.arms
    config = JacobianConfig(moves=args.steps, arms=arms)
    record = teach_jacobian(
        env_id,
        env_kwargs,
        args.out,
        config,
        args.seed,
        "pkm-gym " + shlex.join(sys.argv[1:]),
        progress=not args.quiet,
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return _boundary_run_done(record, args.out, "epochs", record["final_check"])


def _resume_jacobian(args: argparse.Namespace, folder: Path, run: dict[str, Any]) -> int:
    """``train --resume DIR`` of a learned Jacobian: its moves collected again, then the
    fit from its checkpoint to its last epoch."""
    from pkm_gym.controllers.learning.jacobian_training import resume_jacobian

    moves = run["config"]["moves"]
    if args.steps is not None and args.steps != moves:
        raise ValueError(
            f"--steps {args.steps}: the learned Jacobian in {folder} is fitted to its "
            f"{moves} moves, over a schedule of its epochs; leave --steps out"
        )
    record = resume_jacobian(
        folder,
        "pkm-gym " + shlex.join(sys.argv[1:]),
        progress=not args.quiet,
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return _boundary_run_done(record, folder, "epochs", record["final_check"])


def _boundary_run_done(
    record: dict[str, Any], folder: Path, unit: str, final: dict[str, Any] | None
) -> int:
    """Print the summary of a DAgger or Jacobian run (``unit``: what its boundaries
    count); a run stopped by a signal says how to resume it (status 128 + the signal's
    number, as the shell gives a process it stopped)."""
    import signal

    done = record[f"{unit}_done"]
    print(json.dumps({"out": str(folder), f"{unit}_done": done, **(final or {})}, indent=2))
    name = record["stopped_by_signal"]
    if name is None:
        return 0
    print(
        f"stopped by {name} after {done} {unit}, checkpointed; resume with: pkm-gym "
        f"train --resume {shlex.quote(str(folder))}",
        file=sys.stderr,
    )
    return 128 + signal.Signals[name].value


def _imitate(args: argparse.Namespace, env_id: str, env_kwargs: dict) -> int:
    """DAgger (or BC: beta 1 throughout) from pkm, ``--steps`` env steps of collection."""
    from pkm_gym.controllers.learning.imitation import DaggerConfig, imitate

    arms = args.num_envs if args.num_envs > 1 else DaggerConfig.arms
    iterations = max(1, args.steps // (arms * DaggerConfig.horizon))
    config = DaggerConfig(
        iterations=iterations, arms=arms, beta_decay=1.0 if args.algo == "bc" else 0.5
    )
    record = imitate(
        env_id,
        env_kwargs,
        args.out,
        config,
        seed=args.seed,
        command="pkm-gym " + shlex.join(sys.argv[1:]),
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return _boundary_run_done(record, args.out, "iterations", record["final_eval"])


def _resume_imitation(args: argparse.Namespace, folder: Path, run: dict[str, Any]) -> int:
    """``train --resume DIR`` of DAgger or BC: on from its checkpoint to its iterations,
    or to those of a new ``--steps`` (env steps of ``arms * horizon`` an iteration)."""
    from pkm_gym.controllers.learning.imitation import resume_imitation

    config = run["config"]
    iterations = None
    if args.steps is not None:
        iterations = max(1, args.steps // (config["arms"] * config["horizon"]))
    record = resume_imitation(
        folder,
        iterations,
        "pkm-gym " + shlex.join(sys.argv[1:]),
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return _boundary_run_done(record, folder, "iterations", record["final_eval"])


def _video(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.harness.episode import trusted
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.benchmarks.media.video_episode import pose_text, record_video

    suite = ad_hoc_suite(args.env, args.env_kwargs or "", str(args.seed))
    spec = trusted(args.controller) if args.trust_model else args.controller
    _claim_output(args.out, "--out", args.force, folder=False)
    record = record_video(suite, spec, args.seed, args.out, args.fps)
    outcome = "solved" if record["success"] else f"failed ({record['failure']})"
    video = record["video"]
    pose = record.get("final_position_error_mm"), record.get("final_orientation_error_deg")
    pose_part = f", pose error {pose_text(*pose)}" if None not in pose else ""
    print(
        f"{record['suite']}, {args.controller}, seed {args.seed}: {outcome} in "
        f"{_count(record['iterations'], 'iteration')}, final error {record['final_px']:.2f} "
        f"px{pose_part}; wrote {args.out} ({_count(video['frames'], 'frame')} at "
        f"{video['fps']:g} fps, {video['seconds']:.1f} s)"
    )
    return 0


def _perf(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.checks.perf import run_perf, table

    _claim_output(args.out, "--out", args.force, folder=False)
    result = run_perf(
        args.out, args.quick, progress=not args.quiet, only=args.case, repeats=args.repeats
    )
    print(table(result), end="")
    print(f"{result['machine']}; wrote {args.out}")
    return 0


def _goal_image(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.hardware.simulated import write_task_frames

    files = [("--out", args.out)] + ([("--start", args.start)] if args.start else [])
    for option, path in files:
        if path.suffix.lower() != ".png":
            raise ValueError(f"{option} must be a .png file (lossless: marker colours kept)")
    if args.start is not None and args.start.resolve() == args.out.resolve():
        raise ValueError("--start and --out name the same file")
    suite = ad_hoc_suite(args.env, args.env_kwargs or "", str(args.seed))
    for option, path in files:
        _claim_output(path, option, args.force, folder=False)
    env = suite.make_env()
    try:
        goal_px = write_task_frames(env, args.seed, args.out, args.start)
        joints = env.unwrapped.n_joints
    finally:
        env.close()
    markers = ", ".join(f"({x:.1f}, {y:.1f})" for x, y in goal_px.reshape(-1, 2))
    start = f" and its start to {args.start}" if args.start else ""
    print(f"wrote the goal of {suite.label}, seed {args.seed}, to {args.out}{start}")
    print(f"goal markers (px): {markers}")
    camera = shlex.quote(str(args.start.parent)) if args.start else "FRAMES"
    print(
        f"try: pkm-gym servo --camera {camera} --goal {shlex.quote(str(args.out))} "
        f"--joints {joints} --out DIR"
    )
    return 0


def _figures(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.figures.reproduce import make_figures

    _claim_output(args.out, "--out", args.force, folder=True)
    checks = make_figures(args.out, quick=args.quick)
    for check in checks:
        print(f"{'holds' if check.holds else 'FAILS'}  {check.figure}: {check.measured}")
    held = sum(check.holds for check in checks)
    verb = "holds" if held == 1 else "hold"
    print(f"{held} of {_count(len(checks), 'check')} {verb}; wrote {args.out / 'figures.md'}")
    return 0


def _add_env_arguments(
    parser: argparse.ArgumentParser, seeds: bool, required: bool | None = None
) -> None:
    """--env (required unless ``seeds`` or ``required`` says not), --env-kwargs and,
    with ``seeds``, --seeds."""
    parser.add_argument(
        "--env",
        required=not seeds if required is None else required,
        help="env id, e.g. pkm_gym/Puma560EyeToHand-v0",
    )
    parser.add_argument(
        "--env-kwargs",
        type=_env_kwargs_text,
        default="",
        help="env kwargs as JSON, e.g. '{\"n_joints\": 3}'",
    )
    if seeds:
        parser.add_argument("--seeds", type=_seed_text, help="seeds: 0-99, or 1,5,9 (default 0-9)")


def _view(args: argparse.Namespace) -> int:
    from pkm_gym.viewer.command import run_view

    return run_view(args)


def _add_force_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help="write over an existing output (a file, or a folder that holds files)",
    )


def _add_trust_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trust-model",
        action="store_true",
        help="allow stable-baselines3 pickle files (.zip, .pkl), which run any code they "
        "hold: only for models from a trusted source",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pkm-gym`` and its subcommands."""
    parser = _Parser(prog="pkm-gym", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"pkm-gym {pkm_gym.__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    render = commands.add_parser(
        "render-model",
        help="render an arm from one of its cameras, with the projected markers drawn",
    )
    render.add_argument("--robot", choices=sorted(ROBOTS), default="puma560", help="the arm")
    render.add_argument(
        "--camera",
        choices=CAMERAS,
        default="eye_to_hand",
        help="eye_to_hand (the fixed camera) or eye_in_hand (the wrist camera)",
    )
    render.add_argument("--out", type=_output_file, required=True, help="PNG file to write")
    render.add_argument(
        "--q",
        type=_parse_q,
        default=None,
        help="joint angles in degrees, comma-separated (default: a display pose; for "
        "eye_in_hand, a seeded configuration that sees every landmark)",
    )
    render.add_argument(
        "--size",
        type=int,
        nargs=2,
        default=(640, 480),
        metavar=("WIDTH", "HEIGHT"),
        help="image size in pixels",
    )
    render.add_argument(
        "--seed", type=int, default=0, help="seed of the eye_in_hand configuration search"
    )
    _add_force_argument(render)
    render.set_defaults(handler=_render_model)

    demo = commands.add_parser(
        "demo",
        help="one PKM episode on the 6-joint PUMA 560 (fixed camera): video and plots",
    )
    demo.add_argument(
        "--out", type=_output_folder, default=Path("pkm-gym-demo"), help="output folder"
    )
    demo.add_argument("--seed", type=int, default=1, help="task seed")
    demo.add_argument("--gif", action="store_true", help="also write demo.gif")
    demo.add_argument(
        "--fps",
        type=_positive,
        default=None,
        help=FPS_HELP + "; demo.gif without it: 10 fps",
    )
    _add_force_argument(demo)
    demo.set_defaults(handler=_demo)

    bench = commands.add_parser(
        "bench",
        help="score controllers on seeded tasks: table, plots, episodes.jsonl",
        description="Score controllers on seeded tasks. Each episode is appended to "
        "DIR/episodes.jsonl as it finishes; Ctrl-C keeps what finished (resume with "
        "--resume DIR). Defaults for --workers, --out, --backend and --address come from "
        "the [bench] table of pkm-gym.toml in the working directory, or of --config FILE.",
    )
    bench.add_argument(
        "--suite",
        help="a shipped suite (smoke, default, vision, heldout, pose) or a FILE.toml of suites",
    )
    _add_env_arguments(bench, seeds=True)
    bench.add_argument(
        "--controllers",
        default=None,
        help="comma-separated: pkm, broyden, ibvs-exact, ibvs-goal, sb3:PATH_OR_NAME, "
        "with parameters as pkm[law=gradient,gain=0.5]; replaces each suite's list "
        f"(default: the suite file's; with --env, {DEFAULT_CONTROLLERS})",
    )
    bench.add_argument(
        "--out", type=_output_folder, default=None, help="output folder (new or empty)"
    )
    again = bench.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        type=Path,
        nargs="?",
        const=True,
        metavar="DIR",
        help="finish the run in DIR (or in --out): run only the episodes it lacks "
        "(with its own suites unless --suite or --env is given)",
    )
    again.add_argument("--force", action="store_true", help="replace the previous run in --out")
    bench.add_argument(
        "--workers", type=_at_least_one, default=None, help="local processes (default: cores)"
    )
    bench.add_argument(
        "--backend", choices=("local", "ray"), default=None, help="local (default) or ray"
    )
    bench.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray)")
    bench.add_argument(
        "--config", type=Path, default=None, help="preferences file (default: ./pkm-gym.toml)"
    )
    bench.add_argument(
        "--batch-policies",
        action="store_true",
        help="score learned policies (sb3:) on each suite's tasks in one native vector env "
        "(same records, faster; not for image features or position control)",
    )
    bench.add_argument("--quiet", action="store_true", help="no progress bar")
    bench.add_argument(
        "--rerun",
        type=_output_file,
        default=None,
        metavar="FILE.rrd",
        help="also write the run's episodes to a Rerun recording (the rerun extra): the "
        "task camera's frame, features, error, joint angles and Jacobian estimates at "
        "every step (about 40 kB a step)",
    )
    _add_trust_argument(bench)
    bench.set_defaults(handler=_bench)

    report = commands.add_parser(
        "report", help="summary and plots of a bench folder from its episodes.jsonl"
    )
    report.add_argument("folder", type=Path, help="a pkm-gym bench output folder")
    report.set_defaults(handler=_report)

    train = commands.add_parser(
        "train",
        help="train a stable-baselines3 policy on an env",
        description="Train a policy. The run checkpoints into OUT/checkpoint at intervals "
        "and on Ctrl-C or SIGTERM, which stop it at its next checkpoint; --resume OUT "
        "continues it to the result an unbroken run reaches (docs/training.md).",
    )
    train.add_argument(
        "--algo",
        choices=("sac", "ppo", "sbx-sac", "sbx-tqc", "sbx-crossq", "dagger", "bc", "jacobian"),
        help="sac, ppo: stable-baselines3 reinforcement learning; sbx-sac, sbx-tqc, "
        "sbx-crossq: the same in JAX (the sbx extra), an update per env step; "
        "dagger, bc: imitation "
        "of the pkm controller (DAgger, or behaviour cloning); jacobian: a network J(q) "
        "learned from random moves (--steps of them), run as jacobian-net:DIR",
    )
    _add_env_arguments(train, seeds=False, required=False)
    train.add_argument(
        "--steps",
        type=int,
        help="env steps to train for (with --resume: a new budget, at least the steps done; "
        "with --dataset: minibatches of 256, default 20000)",
    )
    train.add_argument(
        "--dataset",
        metavar="NAME",
        help="with --algo bc: clone the expert's steps of this Minari dataset (pkm-gym "
        "dataset; under MINARI_DATASETS_PATH) instead of collecting them",
    )
    train.add_argument("--out", type=_output_folder, help="output folder")
    train.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="continue the run in DIR from its checkpoint, with its own options",
    )
    train.add_argument(
        "--checkpoint-every",
        type=_at_least_one,
        default=None,
        help="between checkpoints: env steps for sac and ppo (default 100000; at the first "
        "rollout boundary after them), iterations for dagger and bc, epochs for jacobian "
        "(default 1)",
    )
    train.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the policy's initialisation and the tasks (default: 0)",
    )
    train.add_argument(
        "--max-wall-s",
        type=_non_negative,
        default=None,
        help="stop after this many seconds (default: no limit)",
    )
    train.add_argument(
        "--num-envs",
        type=_at_least_one,
        default=None,
        help="arms of the native vector env stepped together (default 1: one env)",
    )
    train.add_argument(
        "--hp",
        type=_json_object,
        default=None,
        metavar="JSON",
        help="sac, ppo, sbx-*: hyperparameters replacing the table's in rl_hyperparams.toml, "
        "as a JSON object (tables merged key by key), e.g. '{\"learning_rate\": 3e-4}'",
    )
    train.add_argument(
        "--utd",
        type=_positive,
        default=None,
        metavar="RATIO",
        help="sac, sbx-*: gradient steps per env step (the update-to-data ratio; with N "
        "arms, N * RATIO updates a step must be whole); default: the table's",
    )
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_force_argument(train)
    train.set_defaults(handler=_train, train_parser=train)

    video = commands.add_parser("video", help="one episode of a controller as mp4 or GIF")
    _add_env_arguments(video, seeds=False)
    video.add_argument("--controller", default="pkm", help="controller spec (see bench)")
    video.add_argument("--seed", type=int, default=0, help="task seed")
    video.add_argument("--out", type=_output_file, required=True, help="FILE.mp4 or FILE.gif")
    video.add_argument("--fps", type=_positive, default=None, help=FPS_HELP)
    _add_force_argument(video)
    _add_trust_argument(video)
    video.set_defaults(handler=_video)

    perf = commands.add_parser("perf", help="throughput side by side: env, bare loop, Reacher")
    perf.add_argument(
        "--out", type=_output_file, default=Path("perf.json"), help="JSON file to write"
    )
    perf.add_argument("--quick", action="store_true", help="few steps (a smoke run)")
    perf.add_argument("--quiet", action="store_true", help="no progress bar")
    perf.add_argument(
        "--case",
        action="append",
        metavar="NAME",
        help="run only this case (repeatable; the names are the JSON's, e.g. "
        "native_1024_staggered, reacher)",
    )
    perf.add_argument(
        "--repeats", type=_at_least_one, help="interleaved rounds (default 5; --quick 2)"
    )
    _add_force_argument(perf)
    perf.set_defaults(handler=_perf)

    figures = commands.add_parser(
        "figures", help="the report's figures from these models, each with its measured check"
    )
    figures.add_argument(
        "--out", type=_output_folder, default=Path("docs/figures"), help="output folder"
    )
    figures.add_argument("--quick", action="store_true", help="coarse sampling (a smoke run)")
    _add_force_argument(figures)
    figures.set_defaults(handler=_figures)

    servo = commands.add_parser(
        "servo",
        help="a controller on a camera (or video, or image folder) with a dry-run arm, "
        "features drawn over each frame; or, with --env, on an env's tasks through the "
        "simulated arm and camera",
    )
    servo.add_argument("--camera", help="a camera index (0), a video file or a folder of images")
    servo.add_argument(
        "--goal",
        type=Path,
        help="with --camera: an image of the markers at the goal (pkm-gym goal-image "
        "writes a simulated task's)",
    )
    servo.add_argument(
        "--arm",
        type=_arm_text,
        default=None,
        metavar="{dry-run,ur:HOST}",
        help="with --camera: dry-run logs each command and moves nothing; ur:HOST drives "
        "a UR through ur-rtde (the ur extra; docs/hardware.md, Running on a UR5e)",
    )
    servo.add_argument(
        "--robot", choices=sorted(ROBOTS), default=None, help="dry-run arm's limits (puma560)"
    )
    servo.add_argument("--joints", type=int, default=6, help="dry-run arm's controlled joints")
    servo.add_argument(
        "--q",
        type=_parse_q,
        default=None,
        help="dry-run arm's joint angles, degrees, comma-separated (default: mid-range)",
    )
    servo.add_argument(
        "--max-step", type=float, default=0.05, help="largest joint move per step, rad"
    )
    servo.add_argument(
        "--speed",
        type=float,
        default=None,
        help="with --arm ur: moveJ speed, rad/s (default 1.05, URScript's; at most 3.14)",
    )
    servo.add_argument(
        "--acceleration",
        type=float,
        default=None,
        help="with --arm ur: moveJ acceleration, rad/s^2 (default 1.4, URScript's; at most 40)",
    )
    servo.add_argument(
        "--span",
        type=float,
        default=30.0,
        help="with --arm ur: each joint stays within SPAN degrees of where it started",
    )
    servo.add_argument(
        "--markers", type=int, default=4, help="marker colours tracked with --camera"
    )
    servo.add_argument(
        "--controller", default="pkm", help="controller spec, e.g. pkm[law=gradient]"
    )
    servo.add_argument("--steps", type=int, default=200, help="step budget of an episode")
    servo.add_argument("--success-px", type=float, default=1.0, help="RMS error that ends it, px")
    servo.add_argument(
        "--window",
        action="store_true",
        help="show the frames in a window (needs a display and an OpenCV with a GUI); "
        "otherwise they are written to OUT/frames",
    )
    servo.add_argument(
        "--out",
        type=_output_folder,
        required=True,
        help="folder for episodes.jsonl and frames (new or empty)",
    )
    servo.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_force_argument(servo)
    _add_env_arguments(servo, seeds=True)
    servo.set_defaults(handler=_servo)

    goal = commands.add_parser(
        "goal-image",
        help="the task camera's frame of a seeded task at its goal (and start) as PNG "
        "files, without the ghost or overlays: servo --goal and --camera take them",
    )
    _add_env_arguments(goal, seeds=False)
    goal.add_argument("--seed", type=int, default=0, help="task seed")
    goal.add_argument("--out", type=_output_file, required=True, help="PNG file of the goal")
    goal.add_argument(
        "--start",
        type=_output_file,
        default=None,
        help="also a PNG file of the start, e.g. in a folder of its own for servo --camera",
    )
    _add_force_argument(goal)
    goal.set_defaults(handler=_goal_image)

    dataset = commands.add_parser(
        "dataset",
        help="a controller's episodes on one suite as a Minari dataset for offline RL "
        "(the offline extra)",
        description="Run a controller on every seeded task of one suite, as bench runs it, "
        "and write the episodes (observations, actions, rewards, terminations, truncations, "
        "infos) as the Minari dataset NAME under MINARI_DATASETS_PATH (default "
        "~/.minari/datasets), episode by episode: Ctrl-C keeps every finished episode "
        "(finish with --resume). Load it with minari.load_dataset(NAME).",
    )
    dataset.add_argument(
        "--suite", help="a shipped suite (smoke, default, vision, heldout, pose) or a FILE.toml"
    )
    dataset.add_argument(
        "--suite-name", default=None, help="the suite of a file that holds several"
    )
    _add_env_arguments(dataset, seeds=True)
    dataset.add_argument("--controller", default="pkm", help="controller spec (see bench)")
    dataset.add_argument(
        "--out",
        required=True,
        metavar="NAME",
        help="Minari dataset id, (namespace/)name-vN, e.g. pkm_gym/puma560-3j/pkm-v0",
    )
    again = dataset.add_mutually_exclusive_group()
    again.add_argument(
        "--resume", action="store_true", help="finish the dataset NAME: run the seeds it lacks"
    )
    again.add_argument("--force", action="store_true", help="replace the dataset NAME")
    dataset.add_argument("--quiet", action="store_true", help="no progress bar")
    dataset.set_defaults(handler=_dataset)

    replay = commands.add_parser(
        "replay",
        help="feed the logged measurements of episodes to a controller and compare its "
        "actions with the logged ones",
    )
    replay.add_argument("episodes", type=Path, help="an episodes.jsonl (or its folder)")
    replay.add_argument(
        "--controller", default=None, help="controller spec (default: each episode's own)"
    )
    replay.add_argument(
        "--limit", type=_at_least_one, default=None, help="replay at most this many"
    )
    replay.add_argument(
        "--allow-skip",
        action="store_true",
        help="exit 0 even if some episodes cannot be replayed (no step log, privileged "
        "info, an env that cannot be made); they are listed either way",
    )
    replay.set_defaults(handler=_replay)
    view = commands.add_parser(
        "view",
        help="watch and drive an episode in the browser (the view extra), or step through "
        "a logged one",
    )
    view.add_argument("--env", default="pkm_gym/Puma560EyeToHand-v0", help="env id")
    view.add_argument("--env-kwargs", type=_env_kwargs_text, default="", help="env kwargs as JSON")
    view.add_argument("--controller", default="pkm", help="controller spec (see bench)")
    view.add_argument("--seed", type=int, default=0, help="task seed")
    view.add_argument(
        "--replay",
        type=Path,
        default=None,
        metavar="FILE",
        help="an episodes.jsonl: step through its logged episodes instead",
    )
    view.add_argument("--host", default="127.0.0.1", help="address to serve on")
    view.add_argument("--port", type=int, default=8080, help="port to serve on")
    view.add_argument(
        "--out",
        type=_output_folder,
        default=Path("pkm-gym-view"),
        help="the folder Save writes episodes.jsonl into",
    )
    view.add_argument(
        "--rerun",
        type=_output_file,
        default=None,
        metavar="FILE.rrd",
        help="also log every state shown to a Rerun recording (the rerun extra)",
    )
    _add_force_argument(view)
    _add_trust_argument(view)
    view.set_defaults(handler=_view)
    for command in commands.choices.values():
        command.add_argument("--debug", action="store_true", help="show an error's traceback")
    return parser


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, _Parser]:
    """The subcommands' parsers by name."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _check_env(args: argparse.Namespace) -> None:
    """Make the env that ``--env`` and ``--env-kwargs`` name once, so that an unknown or
    bad option is a usage error before anything runs."""
    if getattr(args, "env", None) is None:
        return
    import gymnasium as gym

    from pkm_gym.benchmarks.harness.suites import check_env_id

    check_env_id(args.env)
    try:
        gym.make(args.env, **json.loads(args.env_kwargs or "{}")).close()
    except (TypeError, ValueError) as error:  # the env's errors for unknown and bad options
        # gym.make re-raises the env's TypeError with all its kwargs appended; the env's
        # own error is its cause.
        wrapped = isinstance(error, TypeError) and isinstance(error.__cause__, TypeError)
        raise ValueError(f"--env-kwargs: {error.__cause__ if wrapped else error}") from error


def _without_missing_policies(suites: list) -> list:
    """``suites`` as they are, or, without the rl extra, without the learned policies a
    suite lists for itself (``extra_controllers``), saying so in one line; policies named
    with ``--controllers`` still fail, naming the extra."""
    from dataclasses import replace

    from pkm_gym.extras import EXTRAS, has_extra

    if has_extra("rl"):
        return suites
    kept, skipped = [], set()
    for suite in suites:
        extra = tuple(spec for spec in suite.extra_controllers if not spec.startswith("sb3:"))
        skipped |= set(suite.extra_controllers) - set(extra)
        kept.append(replace(suite, extra_controllers=extra))
    if skipped:
        print(
            f"skipping {', '.join(sorted(skipped))}: learned policies need the rl extra: "
            f"{EXTRAS['rl'][1]}",
            file=sys.stderr,
        )
    return kept


def _named_extra(error: Exception) -> Exception:
    """A ModuleNotFoundError of an optional extra's module as the extra to install."""
    from pkm_gym.extras import EXTRAS, MissingExtraError, extra_of

    if isinstance(error, ModuleNotFoundError) and error.name and extra_of(error.name):
        name = extra_of(error.name)
        hint = EXTRAS[name][1]
        return MissingExtraError(f"{error.name} is missing: this needs the {name} extra: {hint}")
    return error


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm-gym``: returns 0, or exits with one line on stderr, status 2
    for bad arguments or values and 1 when the run fails (``--debug`` shows the
    traceback instead)."""
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # argparse would name pkm-gym, not the subcommand, for these
        command = _subparsers(parser)[args.command]
        command.usage_error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        _check_env(args)
        return args.handler(args)
    except Exception as error:
        if args.debug:
            raise
        error = _named_extra(error)
        usage = isinstance(error, ValueError)
        plain = usage or isinstance(error, OSError | ImportError)
        message = str(error) if plain else repr(error)
        line = f"{parser.prog} {args.command}: error: {_one_line(message)}"
        parser.exit(2 if usage else 1, line + "\n")


if __name__ == "__main__":
    sys.exit(main())
