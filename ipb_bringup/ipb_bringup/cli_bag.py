"""Bag tools: ``ipb bag info BAG``, ``ipb bag recover BROKEN FIXED``, ``ipb bag import ...``."""
import importlib

from ipb_msgs import bag
from ipb_msgs.outputs import Outputs

#: bag sub-commands implemented in other packages' modules.
EXTERNAL = {"import": "ipb_sim.cli_import", "play": "ipb_bringup.cli_play"}


def add_arguments(parser):
    sub = parser.add_subparsers(dest="action", required=True)
    info = sub.add_parser("info", help="topics and message counts of a bag")
    info.add_argument("bag")
    rec = sub.add_parser("recover", help="rewrite a truncated bag (killed recorder) as a complete one")
    rec.add_argument("broken")
    rec.add_argument("fixed")
    for name, module in EXTERNAL.items():
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue
        p = sub.add_parser(name, help=(mod.__doc__ or "").strip().splitlines()[0])
        mod.add_arguments(p)
        p.set_defaults(external=mod, prog=f"ipb bag {name}")


def main(args):
    if getattr(args, "external", None) is not None:
        return args.external.main(args)
    if args.action == "info":
        counts = bag.topics(args.bag)
        for topic, n in sorted(counts.items()):
            print(f"{topic:40s} {n:8d}")
        print(f"{'total':40s} {sum(counts.values()):8d}")
    else:
        with Outputs(inputs=[args.broken], labels={"fixed": "FIXED"}, fixed=args.fixed) as outs:
            n = bag.recover(args.broken, outs.fixed)
        print(f"recovered {n} messages from {args.broken} into {args.fixed}")
    return 0
