"""Controller nodes (LQR, PID, swing-up), safety envelope and limit-switch calibration."""
