"""The folder form of ``ipb diagnose``: arguments, when it applies, and its terminal output (:mod:`.batch`)."""

from ipb_msgs.errors import UsageError

from .errors import DiagnoseError


def add_batch_arguments(parser):
    """``--out``, ``--workers``, ``--scheduler``."""
    parser.add_argument("--out", metavar="DIR",
                        help="diagnose every recording named into DIR/NAME/ (JSON, report, improved rig, "
                             "summary), skipping those already complete there; prints a summary table")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="processes of the embedded Dask LocalCluster, 1 thread each (default: one per core)")
    where.add_argument("--scheduler", metavar="tcp://HOST:8786",
                       help="a running Dask scheduler (dask scheduler; dask worker ADDRESS --nthreads 1 on "
                            "each machine) instead of the embedded cluster")


def is_batch(args):
    """Whether the arguments ask for the folder form (``--out``, several recordings, a folder or a glob)."""
    from .batch import expand
    if args.out or args.workers or args.scheduler:
        return True
    if len(args.bag) > 1:
        return True
    from pathlib import Path
    one = Path(args.bag[0])
    if one.exists():
        return one.is_dir() and not (one / "metadata.yaml").is_file()
    return len(expand(args.bag)) > 1 if set("*?[") & set(args.bag[0]) else False


def run_batch(args, say, replay=None):
    """Run the folder form; exit status 0, or 2 (one line) when a recording could not be diagnosed.

    ``replay``: the closed-loop replay each job passes to the diagnosis (:func:`.cli.main`).
    """
    from ipb_msgs.rig import load_rig

    from . import batch, batch_table
    if not args.out:
        raise UsageError("several recordings need --out DIR (each one's results go into DIR/NAME/)")
    for flag, value in (("--json", args.json_out), ("--report", args.report), ("--rig-out", args.rig_out)):
        if value:
            raise UsageError(f"{flag} is for one recording; with --out DIR each recording's results "
                             f"are in DIR/NAME/")
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be at least 1")
    paths = batch.expand(args.bag)
    rig = load_rig(args.rig)
    try:
        rows = batch.run_folder(paths, args.out, rig, batch.settings_of(args), args.workers, args.scheduler,
                                say, replay)
    except KeyboardInterrupt:
        say(f"interrupted: the recordings finished so far are complete in {args.out}; the same command "
            f"resumes with the others")
        raise
    except OSError as exc:  # no scheduler at that address
        if args.scheduler:
            raise DiagnoseError(f"cannot reach the scheduler at {args.scheduler}: {exc}") from None
        raise
    for line in batch_table.markdown(rows):
        print(line)
    print(f"summary: {args.out}/summary.md")
    failed = [r for r in rows if r["status"].startswith("failed")]
    if failed:
        raise DiagnoseError(f"{len(failed)} of {len(rows)} recordings could not be diagnosed (first: "
                            f"{failed[0]['recording']}, {failed[0]['status']})")
    return 0
