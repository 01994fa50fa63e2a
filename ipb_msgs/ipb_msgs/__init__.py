"""Interface contract of the inverted pendulum bench: topic names, joint names, conventions, JointState helpers, QoS and the loopback DDS profile."""
