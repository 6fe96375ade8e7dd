"""Experiments: configs (TOML), one run (train, evaluate, value exactly), the paper's Table I."""
