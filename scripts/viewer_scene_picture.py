"""The 3-D scene as a Foxglove client receives it: decoded from the WebSocket, drawn side-on, and dumped.

Starts the viewer's server in process, sends one bench state (cart at +0.2 m, pendulum at 150°,
right limit switch pressed), reads ``/ipb/viewer/scene`` and ``/tf`` back with a Foxglove
WebSocket client (protobuf decoded from the advertised schema, as Foxglove does), draws every
cube and sphere in the pendulum plane (X right, Z up, as seen from the camera) and writes the
decoded messages as JSON.

    python scripts/viewer_scene_picture.py [--png docs/img/viewer_scene.png] [--json docs/viewer/scene_sample.json]
"""
import argparse
import json
import math
import sys
import types
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from google.protobuf.json_format import MessageToDict  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from viewer_client import FoxgloveClient  # noqa: E402

from ipb_bringup.viewer import feed, scene, server  # noqa: E402
from ipb_msgs import contract  # noqa: E402
from ipb_msgs.rig import load_rig  # noqa: E402

X, THETA = 0.2, math.radians(150.0)


def _joint_state(t, x, theta):
    stamp = types.SimpleNamespace(sec=int(t), nanosec=0)
    return types.SimpleNamespace(name=["cart", "pendulum"], position=[x, theta], velocity=[],
                                 header=types.SimpleNamespace(stamp=stamp))


def _rgba(c):
    return (c.r, c.g, c.b, c.a)


def draw(update, tf, path):
    offset = {t.child_frame_id: (t.translation.x, t.translation.z) for t in tf.transforms}
    fig, ax = plt.subplots(figsize=(9, 4.2))
    for e in update.entities:
        ox, oz = offset.get(e.frame_id, (0.0, 0.0))
        for cube in e.cubes:
            p, q, s = cube.pose.position, cube.pose.orientation, cube.size
            ang = 2 * math.atan2(q.y, q.w)  # rotation about +Y: x' = x cos + z sin, z' = -x sin + z cos
            corners = []
            for dx, dz in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                lx, lz = dx * s.x / 2, dz * s.z / 2
                corners.append((ox + p.x + lx * math.cos(ang) + lz * math.sin(ang),
                                oz + p.z - lx * math.sin(ang) + lz * math.cos(ang)))
            ax.add_patch(Polygon(corners, closed=True, color=_rgba(cube.color), label=e.id))
        for sph in e.spheres:
            ax.add_patch(Circle((ox + sph.pose.position.x, oz + sph.pose.position.z), sph.size.x / 2,
                                color=_rgba(sph.color)))
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylim(-0.2, 0.6)
    ax.set_xlabel("X [m] (track, +x right seen from the camera)")
    ax.set_ylabel("Z [m] (up)")
    ax.set_title(f"/ipb/viewer/scene + /tf as received: x = {X} m, theta = {math.degrees(THETA):.0f} deg, "
                 "right switch pressed")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--png", default="docs/img/viewer_scene.png")
    ap.add_argument("--json", default="docs/viewer/scene_sample.json")
    args = ap.parse_args()
    geom = scene.BenchGeometry.from_rig(load_rig("thesis"))
    srv = server.ViewerServer(port=0, http_port=0, geometry=geom)
    fd = feed.Feed(geom)
    client = FoxgloveClient(f"ws://127.0.0.1:{srv.port}")
    try:
        assert client.pump(10, lambda: feed.SCENE in client.channels and feed.TF in client.channels)
        client.subscribe([feed.SCENE, feed.TF])
        client.pump(1.0)
        srv.publish(fd.handle(contract.LIMIT_RIGHT, types.SimpleNamespace(data=True)))
        srv.publish(fd.handle(contract.JOINT_STATES, _joint_state(1.0, X, THETA)))
        assert client.pump(10, lambda: client.messages.get(feed.SCENE) and client.messages.get(feed.TF))
        update, tf = client.messages[feed.SCENE][-1][1], client.messages[feed.TF][-1][1]
    finally:
        client.close()
        srv.close()
    draw(update, tf, args.png)
    Path(args.json).write_text(json.dumps({"state": {"x_m": X, "theta_rad": THETA, "right_switch": True},
                                           feed.SCENE: MessageToDict(update), feed.TF: MessageToDict(tf)},
                                          indent=1) + "\n")
    bob = next(e for e in update.entities if e.id == "pendulum").spheres[0].pose.position
    print(f"{args.png}, {args.json}: bob at world ({X + bob.x:.4f}, {bob.z:.4f}) m; contract "
          f"({X + 0.517 * math.sin(THETA):.4f}, {-0.517 * math.cos(THETA):.4f}) m")


if __name__ == "__main__":
    main()
