"""Semantics of STL over discrete traces: rho, Boolean satisfaction, theta-/theta+, rho_delta."""
