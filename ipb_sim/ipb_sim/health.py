"""The plant simulator's health for ``/diagnostics``, without ROS.

:func:`plant_report` judges one reporting window: the sample rate achieved
against the nominal one (wall clock; a busy machine lowers it, so it warns,
never fails, and a test asserts only that samples flowed), the samples whose
command timed out (the controller went silent: the plant then applies 0 V)
and lockstep samples no command answered in time.
"""
OK, WARN, ERROR, STALE = 0, 1, 2, 3


def plant_report(samples, wall_seconds, rate, time_scale, timeouts, lockstep_timeouts, started=True):
    """``(level, message, values)`` of one window.

    Parameters
    ----------
    samples : int
        Samples published in the window.
    wall_seconds : float
        Window length [s, wall clock].
    rate, time_scale : float
        Nominal sample rate [Hz] and the sim-time / wall-time factor.
    timeouts, lockstep_timeouts : int
        Samples in the window with a timed-out command, and lockstep samples left unanswered.
    started : bool
        False while the plant waits for its subscribers (time held at 0).
    """
    achieved = samples / wall_seconds if wall_seconds > 0 else 0.0
    nominal = rate * time_scale
    values = {"rate_achieved_hz": achieved, "rate_nominal_hz": nominal, "samples": samples,
              "command_timeouts": timeouts, "lockstep_timeouts": lockstep_timeouts}
    if not started:
        return OK, "waiting for subscribers (time held at 0)", values
    if samples == 0:
        return STALE, "no sample published in the last window", values
    if timeouts:
        return WARN, f"command timed out in {timeouts} of {samples} samples (0 V applied)", values
    if lockstep_timeouts:
        return WARN, f"{lockstep_timeouts} lockstep samples unanswered", values
    if achieved < 0.9 * nominal:
        return WARN, f"{achieved:.0f} of {nominal:.0f} samples/s (the machine is late)", values
    return OK, f"{achieved:.0f} samples/s", values
