"""Learning: tau-MDP tables, the product construction, Q-learning and the exact optimum."""
