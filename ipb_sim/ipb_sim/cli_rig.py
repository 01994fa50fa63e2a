"""Show or check rig descriptions: ``ipb rig list | show NAME | check FILE``."""
import yaml

from .plant import Plant
from ipb_msgs.rig import load_rig, preset_names


def add_arguments(parser):
    parser.add_argument("action", choices=["list", "show", "check"])
    parser.add_argument("rig", nargs="?", default="thesis", help="preset name or YAML path")


def main(args):
    if args.action == "list":
        print("\n".join(preset_names()))
        return 0
    rig = load_rig(args.rig)
    plant = Plant(rig)
    if args.action == "show":
        print(yaml.safe_dump(rig.to_dict(), sort_keys=False), end="")
    print(f"# {rig.name}: {len(plant.terms)} terms "
          f"({', '.join(t.name for t in plant.terms)}); moving mass {plant.cart_mass_total:.4g} kg "
          f"(reflected inertia included), pivot inertia {plant.pivot_inertia:.4g} kg m^2, "
          f"small-swing period {plant.small_angle_period():.4f} s" if rig.has_pendulum else
          f"# {rig.name}: cart only, {len(plant.terms)} terms")
    return 0
