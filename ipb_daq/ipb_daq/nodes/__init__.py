"""ROS 2 nodes of ipb_daq (thin wiring; the logic lives in the pure modules)."""
