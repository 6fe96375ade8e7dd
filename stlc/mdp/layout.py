"""The layout of the compiled kernels' parameters: the learner state kinds and the slots of the
integer array `ip` and the float array `fp` that carry a row's parameters into every kernel.

stlc.mdp.tables fills the arrays (`LearningMDP.parameters`); the kernels read them by these
names. numba compiles the names in as constants, so a change here must reach the kernels'
cache (stlc.kernel_cache).
"""

# learner state kinds
TAU, TAU_TIME, PRODUCT = 0, 1, 2

# indices into the integer parameter array `ip`
KIND, BITS, WINDOW, HRZ, DELTA, LAST, RADIX, START, MAXIMUM, STEPS = range(10)
EXPLORE_UNTRIED, TIES_RANDOM, BOOTSTRAP_LAST, DECAY_BEFORE, BACKWARD, OPTIMISTIC = range(10, 16)
SHIFT_K, START_STATE, START_MID = range(16, 19)
N_IP = 19

# indices into the float parameter array `fp`
GAMMA, ALPHA_DECAY, ALPHA_MIN, EPS_DECAY, EPS_MIN, ALPHA_POWER, UPPER = range(7)
N_FP = 7
