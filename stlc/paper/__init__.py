"""The follow-up's Table II, run as a sweep: the one room above `stlc.sweep`, which runs the
experiments of `stlc.experiments` (Table I, which needs no sweep, stays there)."""
