"""ROS 2 nodes of ipb_control (thin wiring around the pure modules)."""
