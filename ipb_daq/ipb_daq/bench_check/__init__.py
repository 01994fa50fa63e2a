"""``ipb bench check``: a guided, safe first-day check of a bench through the DAQ link (no ROS).

:mod:`.link` is the byte pipe (a serial port, or an in-process emulator in
tests), :mod:`.session` drives the motor inside the limit switches and soft
limits and never leaves it driven, :mod:`.steps` are the checks,
:mod:`.prompts` the hand actions, :mod:`.report` the JSON and HTML page.
"""
