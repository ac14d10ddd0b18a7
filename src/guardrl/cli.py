"""``guardrl``: one command per pipeline step. ``guardrl --help`` lists them."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

__all__ = ["main"]

logger = logging.getLogger("guardrl")


def _config(args: argparse.Namespace):
    from guardrl.config import Config
    from guardrl.config_loader import load_config

    return load_config(args.config) if args.config else Config()


def _cmd_train(args: argparse.Namespace) -> None:
    from guardrl.config import ConfigError
    from guardrl.train import train_seeds

    cfg = _config(args)
    progress = False if args.quiet else None
    if len(args.seed) > 1 and "{seed}" not in args.out:
        raise ConfigError(f"--out {args.out!r} must hold '{{seed}}' when training several seeds")
    outs = [args.out.replace("{seed}", str(seed)) for seed in args.seed]
    train_seeds(cfg, args.method, args.seed, outs, progress=progress, command=sys.argv)


def _cmd_evaluate(args: argparse.Namespace) -> None:
    from guardrl.evaluate import evaluate_run

    cfg = _config(args)
    table = evaluate_run(args.run, cfg, progress=not args.quiet)
    _write_table(table, args.out)


def _cmd_values(args: argparse.Namespace) -> None:
    from guardrl.values import run_values

    cfg = _config(args)
    steps = sorted(set(args.step)) if args.step else None  # a step named twice is one step
    table = run_values(args.run, cfg, steps=steps)
    _write_table(table, args.out)


def _cmd_demo(args: argparse.Namespace) -> None:
    from guardrl.front_page import filter_demo_rollouts
    from guardrl.plots import filter_demo

    table = filter_demo_rollouts(range(args.episodes), steps=args.steps)
    if args.table:
        _write_table(table, args.table)
    filter_demo.plot(table, args.out, caption="demo, no training")


def _cmd_sim_limo(args: argparse.Namespace) -> None:
    from guardrl.node_runner import simulated_runs
    from guardrl.onboard import NumpyActor
    from guardrl.trajectories import start_poses

    if args.ros == "2":
        from guardrl.ros2.runner import Ros2Session as Session
    else:
        from guardrl.ros1.runner import RosSession as Session
    cfg = _config(args)
    out = Path(args.out)
    with Session(out / "ros") as session:
        for policy in args.policy:
            method = NumpyActor.load(policy).meta.get("method", Path(policy).parent.name)
            for mode in args.mode:
                folder = out / f"{method}_{mode}"
                simulated_runs(session, policy, start_poses(cfg), mode == "with_cbf", folder, tag=f"{method}_{mode}_",
                               goal=cfg.values.goal, obstacle=cfg.values.obstacle)
                logger.info("%s, %s: %d recordings in %s", method, mode, cfg.trajectories.starts, folder)


def _cmd_supersede(args: argparse.Namespace) -> None:
    from guardrl.config import ConfigError, workflow_config
    from guardrl.config_loader import from_dict
    from guardrl.layout import scale_file as scale_file_of, scale_of
    from guardrl.workflow_glue import run_folders, stale_runs, supersede

    runs = []
    for root in map(Path, args.path):
        if not root.exists():
            raise ConfigError(f"{root} does not exist")
        if args.all:
            runs += run_folders(root)
            continue
        scale = scale_of(root)
        scale_file = Path(args.config) if args.config else (
            scale_file_of(scale) if scale is not None else None)
        if scale_file is None:
            raise ConfigError(f"{root} is not under results/<scale>/: name the scale's file with --config, or use --all")
        overrides = {}
        for item in args.set or []:
            key, sep, value = item.partition("=")
            if not sep or not key:
                raise ConfigError(f"--set {item!r}: expected KEY=VALUE, as Snakemake's --config takes it")
            overrides[key] = value
        data, source = workflow_config(scale_file, args.configfile or [], overrides)
        runs += stale_runs(root, from_dict(data, source=source))
    here = Path.cwd().resolve()
    for run in runs:  # a folder cannot be moved from inside itself (`supersede --all .` in a run folder)
        if run.resolve() == here or run.resolve() in here.parents:
            raise ConfigError(f"{run} holds the current folder ({here}); run supersede from outside it")
    for src, dst in supersede(runs):
        logger.info("moved %s -> %s", src, dst)
    logger.info("%d run folder(s) moved aside; rerun the workflow to train them again", len(runs))


def _cmd_docs(args: argparse.Namespace) -> None:
    from guardrl import docs
    from guardrl.config import ConfigError

    root = Path(args.root)
    if not (root / docs.TEMPLATES).is_dir():
        raise ConfigError(f"{root} holds no {docs.TEMPLATES}/: run 'guardrl docs' from the repository's root (or --root)")
    if args.check:
        stale = docs.check(root)
        for path in stale:
            logger.error("%s differs from its render (docs/templates/%s.j2): run 'guardrl docs'", path, path)
        if stale:
            raise ConfigError(f"{len(stale)} generated page(s) out of date")
        logger.info("every generated page matches its render")
        return
    changed = docs.write(root)
    logger.info("%d generated page(s) written: %s", len(changed), ", ".join(map(str, changed)) or "none changed")


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _writable(path: Path) -> None:
    """Refuse (argparse's one-line error, before any work) a path whose nearest existing folder
    cannot be written, or that passes through a file."""
    import os

    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{path}: {parent} is not writable")


def _file_out(*suffixes: str):
    """An argparse type for an output file: not empty, not an existing folder, writable, with one of
    ``suffixes`` (any if none)."""
    def check(text: str) -> str:
        path = Path(text)
        if not text.strip():
            raise argparse.ArgumentTypeError("an empty path")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a folder; name the file to write")
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: must end in {' or '.join(suffixes)}")
        _writable(path.resolve())
        return text
    return check


def _folder_out(text: str) -> str:
    """An argparse type for an output folder: not empty (an empty --out trained into the current
    folder), not an existing file, writable."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path (name the run folder)")
    path = Path(text.replace("{seed}", "0"))
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    _writable(path.resolve())
    return text


def _write_table(table, out: str) -> None:
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    table.to_csv(tmp, index=False)
    tmp.replace(path)
    logger.info("wrote %s (%d rows)", path, len(table))


def build_parser() -> argparse.ArgumentParser:
    from guardrl.methods import method_names

    parser = argparse.ArgumentParser(prog="guardrl", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("train", help="train a method on one or more seeds with SAC; resumes from checkpoints")
    p.add_argument("--method", required=True, choices=method_names())
    p.add_argument("--seed", required=True, type=int, nargs="+",
                   help="seed(s); with train.backend vectorized, several train in one process")
    p.add_argument("--config", help="YAML config (a scale's, or any subset); defaults: the paper's")
    p.add_argument("--out", required=True, type=_folder_out,
                   help="run folder; with several seeds a pattern holding {seed}")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("evaluate", help="evaluate every policy snapshot of a run, w/ and w/o CBF")
    p.add_argument("--run", required=True, help="run folder written by 'guardrl train'")
    p.add_argument("--config", help="YAML config (its evaluation and env sections are used)")
    p.add_argument("--out", required=True, type=_file_out(".csv"), help="CSV table, one row per episode")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("values", help="critic values min(Q1, Q2)(s, mu(s)) on a grid over the arena")
    p.add_argument("--run", required=True, help="run folder written by 'guardrl train'")
    p.add_argument("--config", help="YAML config (its values section is used)")
    p.add_argument("--step", type=int, action="append", help="snapshot step (repeatable); default: the config's")
    p.add_argument("--out", required=True, type=_file_out(".csv"), help="CSV table, one row per grid cell and step")
    p.set_defaults(func=_cmd_values)

    p = sub.add_parser("demo", help="no training: a policy steering at the obstacle, w/o and w/ the CBF filter")
    p.add_argument("--out", required=True, type=_file_out(".pdf"), help="figure (PDF; a PNG is written beside it)")
    p.add_argument("--table", type=_file_out(".csv"), help="also write the trajectories as CSV")
    p.add_argument("--episodes", type=_positive, default=12)
    p.add_argument("--steps", type=_positive, default=300)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("sim-limo", help="record the trajectory figure's starts on the simulated Limo, through a "
                                        "real ROS 1 master (bash scripts/setup-ros.sh first) or a ROS 2 DDS graph "
                                        "(--ros 2; bash scripts/setup-ros2.sh first)")
    p.add_argument("--ros", choices=["1", "2"], default="1",
                   help="which ROS: 1 (rospy, .bag files) or 2 (rclpy on ROS 2 Jazzy, MCAP bag folders)")
    p.add_argument("--policy", required=True, nargs="+",
                   help="exported NumPy policies (results/<scale>/base/policies/<method>/seed<k>.npz)")
    p.add_argument("--mode", nargs="+", choices=["without_cbf", "with_cbf"], default=["without_cbf", "with_cbf"])
    p.add_argument("--config", help="YAML config whose trajectories and values sections give the starts, goal, "
                                    "obstacle; defaults: the paper's")
    p.add_argument("--out", required=True, type=_folder_out, help="folder for the bags, e.g. recordings/<scale>/sim_limo")
    p.set_defaults(func=_cmd_sim_limo)

    p = sub.add_parser("supersede", help="move run folders the scale's config no longer matches aside "
                                         "(results/<scale>/superseded/); never deletes")
    p.add_argument("path", nargs="+", help="results/<scale> (or any folder under it, or run folders)")
    p.add_argument("--config", help="the scale's YAML file; default workflow/config/<scale>.yaml")
    p.add_argument("--configfile", action="append",
                   help="a file merged over the scale's, as Snakemake's --configfile (repeatable)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="an override, as Snakemake's --config KEY=VALUE (repeatable): runs are judged against "
                        "the config the workflow ran")
    p.add_argument("--all", action="store_true", help="move every run folder under PATH, whatever its config")
    p.set_defaults(func=_cmd_supersede)

    p = sub.add_parser("docs", help="render the generated pages (README's tables, results pages, config reference, "
                                    "rule graph) from docs/templates/ and the published tables")
    p.add_argument("--check", action="store_true", help="write nothing; fail where a page differs from its render")
    p.add_argument("--root", default=".", help="the repository's root (default: the current folder)")
    p.set_defaults(func=_cmd_docs)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``guardrl`` command."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    from guardrl.run_folder import DamagedRun, NoSnapshot, NoSpace, RunConfigMismatch, RunFolderBusy
    from guardrl.config import ConfigError

    try:
        args.func(args)
    except (ConfigError, DamagedRun, NoSnapshot, NoSpace, RunConfigMismatch, RunFolderBusy) as err:
        logger.error("%s", err)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line, the shell's exit status for SIGINT
        resume = (": the same command resumes each run from its last checkpoint (nothing before it is lost)"
                  if args.func is _cmd_train else "")
        logger.error("interrupted%s", resume)
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover - python -m guardrl.cli
    sys.exit(main())
