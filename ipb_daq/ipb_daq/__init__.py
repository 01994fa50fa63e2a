"""Encoder DAQ serial bridge for the Arduino Mega firmware and a firmware emulator."""
