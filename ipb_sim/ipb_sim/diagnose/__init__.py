"""Sim-vs-real mismatch diagnoser: locate it, name the missing physics, fit it, show the gain.

Entry point :func:`ipb_sim.diagnose.pipeline.diagnose`; command line ``ipb diagnose``.
"""
