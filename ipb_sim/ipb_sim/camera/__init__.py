"""Synthetic camera of the bench: pinhole + distortion model, renderer, node and render command."""
