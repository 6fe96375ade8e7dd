"""The reward compiler: Problems 1A/2A (and the exact Problems 1/2) from a checked spec.

The modules, one job each: `bounds` (rho's bounds by interval arithmetic), `normalize` (the
normalisation: the argument's bounds, the offset, beta="auto"), `degeneracy` (rewards that
stop carrying the signal in float64 or float32), `header` (the header of a step reward and the
plug-in constants derived from it), `reward` (the `Reward` and `compile_reward`), `runtime`
(the window-reward pipeline every plug-in embeds), `emit` and `plugin` (a plug-in written and
loaded back), `exact` (the exact objectives over the product state).
"""
