"""The tables a learner and the exact methods read: phi on windows, the formula's minimal window
machine, the product state, and the learner MDP of one experiment row."""
