"""Nonlinear cart-pendulum plant model (pure numpy), rig descriptions and the plant simulator node."""
