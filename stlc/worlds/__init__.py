"""Worlds: locations labelled with signal values, moves per action, slip models."""
