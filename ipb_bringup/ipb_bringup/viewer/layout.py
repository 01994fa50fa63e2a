"""The Foxglove layout for the bench (``docs/foxglove/ipb_layout.json``), built with the SDK's layout types.

3-D scene and camera image on the left; plots of the angle (measured, sim
truth, vision), cart position, voltage and the vision-vs-encoder error on the
right; the controller status as a raw message below.

    python -m ipb_bringup.viewer.layout docs/foxglove/ipb_layout.json
"""
import json
import sys

import foxglove.layouts as fl

from ipb_msgs import contract

from . import feed


def _plot(title, series):
    return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=[
        fl.PlotSeries(value=value, label=label) for value, label in series]))


def bench_layout():
    """The layout as a ``foxglove.layouts.Layout``."""
    three_d = fl.ThreeDeePanel(title="bench", config=fl.ThreeDeeConfig(
        follow_tf="world", topics={feed.SCENE: {"visible": True}}))
    image = fl.ImagePanel(title="camera + tracker overlay",
                          config=fl.ImageConfig(image_mode=fl.ImageModeConfig(image_topic=feed.IMAGE)))
    angle = _plot("pendulum angle [deg]", [(f"{contract.JOINT_STATES}.theta_deg", "measured"),
                                           (f"{contract.SIM_TRUE_JOINT_STATES}.theta_deg", "sim truth"),
                                           (f"{contract.VISION_JOINT_STATES}.theta_deg", "vision")])
    cart = _plot("cart x [m]", [(f"{contract.JOINT_STATES}.x", "measured"),
                                (f"{contract.SIM_TRUE_JOINT_STATES}.x", "sim truth"),
                                (f"{contract.VISION_JOINT_STATES}.x", "vision")])
    volts = _plot("motor voltage [V]", [(f"{contract.MOTOR_VOLTAGE}.voltage", "commanded")])
    error = _plot("vision - encoder", [(f"{feed.VISION_ERROR}.theta_error_deg", "theta [deg]"),
                                       (f"{feed.VISION_ERROR}.x_error", "x [m]")])
    status = fl.RawMessagesPanel(title="controller status", config=fl.RawMessagesConfig(
        topic_path=f"{feed.CONTROL_STATUS}.words"))
    left = fl.SplitContainer(direction="column", items=[fl.SplitItem(proportion=3, content=three_d),
                                                        fl.SplitItem(proportion=2, content=image),
                                                        fl.SplitItem(proportion=1, content=status)])
    right = fl.SplitContainer(direction="column", items=[fl.SplitItem(proportion=1, content=p)
                                                         for p in (angle, cart, volts, error)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1, content=left), fl.SplitItem(proportion=1, content=right)]))


def layout_json():
    """The layout as indented JSON text."""
    return json.dumps(json.loads(bench_layout().to_json()), indent=1) + "\n"


if __name__ == "__main__":
    with open(sys.argv[1], "w") as f:
        f.write(layout_json())
