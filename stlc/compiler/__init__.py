"""The reward compiler: Problems 1A/2A (and the exact Problems 1/2) from a checked spec."""

from stlc.compiler.degeneracy import StlcWarning

__all__ = ["StlcWarning"]
