"""Built-in control laws (plug-ins of :mod:`ipb_control.plugin`)."""
