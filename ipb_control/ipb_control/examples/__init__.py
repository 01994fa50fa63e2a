"""Example control laws for users writing their own (see the README)."""
