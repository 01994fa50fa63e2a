"""ROS 2 nodes of ipb_vision (wiring only; the math is in the pure modules)."""
