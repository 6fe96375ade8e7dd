"""The one record the compiled kernels read: `Tables`, a named tuple of a row's arrays, and the
slots of its two scalar arrays `ip` (integers) and `fp` (floats).

`LearningMDP.tables` (stlc.mdp.tables) is the one place that builds it; every kernel of
stlc.learn takes it as its first argument and reads its fields by name (numba compiles a named
tuple of arrays into a struct, so a field is read as cheaply as a local array). The field order
below is the tuple's order, stated here only. numba compiles the slot numbers in as constants,
so a change here must reach the kernels' cache (stlc.kernel_cache).

A learner state is (k, a window or window class code w, M_0..M_delta); M and phi's values are
"mids": the id of a value among phi's sorted distinct values on this world, plus one, with 0
for -inf and V + 1 for +inf (V values), so that comparing mids compares values.
"""

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array, IntArray

# learner state kinds (ip[KIND])
TAU, TAU_TIME, PRODUCT = 0, 1, 2

# slots of the integer scalars `ip`
KIND, BITS, WINDOW, HRZ, DELTA, LAST, RADIX, START, MAXIMUM, STEPS = range(10)
EXPLORE_UNTRIED, TIES_RANDOM, BOOTSTRAP_LAST, DECAY_BEFORE, BACKWARD, OPTIMISTIC = range(10, 16)
SHIFT_K, START_STATE, START_MID, SETTLE, COUNTERFACTUAL = range(16, 21)
N_IP = 21

# slots of the float scalars `fp`
GAMMA, ALPHA_DECAY, ALPHA_MIN, EPS_DECAY, EPS_MIN, ALPHA_POWER, UPPER = range(7)
N_FP = 7


class Tables(NamedTuple):
    """A row's tables, as every compiled kernel reads them (N world nodes, A actions, K
    successors at most per node and action, C window classes, V phi values, T the last
    sample, D = delta + 1 delays).

    ip: (N_IP,) int64 scalars. KIND the state kind (TAU, TAU_TIME, PRODUCT); BITS bits per
        world node in a code; WINDOW nodes in a tau state's window; HRZ h = hrz(phi); DELTA;
        LAST T; RADIX V + 2, the base of M's code; START the start node; MAXIMUM 1 for an outer
        F (M are running maxima), 0 for G (minima); STEPS actions per episode; EXPLORE_UNTRIED,
        TIES_RANDOM, BOOTSTRAP_LAST, DECAY_BEFORE, BACKWARD, OPTIMISTIC the learner's switches
        (0/1, see QLearningConfig); SHIFT_K the bits of w below k in a key; START_STATE the
        code w of the start s0 s0 ... s0; START_MID phi's mid on the start's window; SETTLE the
        min_d M_d at or beyond which (up for F, down for G) the objective is fixed;
        COUNTERFACTUAL 1 for the product state's counterfactual updates (QLearningConfig).
    fp: (N_FP,) float64 scalars. GAMMA; ALPHA_DECAY, ALPHA_MIN, EPS_DECAY, EPS_MIN the
        schedules; ALPHA_POWER the visit-count learning-rate power (0: off); UPPER a bound of
        the reward (the optimistic tau-state prior).
    succ: (N, A, K) int64 the world's successors of each node and action, -1 where padded.
    cum: (N, A, K) float64 their cumulative probabilities (what the samplers draw from).
    prob: (N, A, K) float64 their probabilities (read only by the exact methods).
    hcodes: (n,) int64 the sorted codes of phi's windows of h nodes (tau states); empty when
        `hid` is dense, or for the product state.
    hid: (n,) int64 phi's value id of each window in `hcodes`, or a dense table indexed by
        the window code itself.
    trans: (C, K') int64 the window quotient (stlc.mdp.quotient): the class code after the
        j-th distinct successor of a class's node, -1 where there is none (product state).
    tmids: (C, K') int64 phi's mid on the window that move completes.
    position: (N, N) int64 j of node v among the distinct successors of node u, -1 if none.
    ahead: (T + 1, C) int64 the best case of phi's counted windows ahead of class c after
        sample k (stlc.mdp.quotient.best_case): the optimistic prior of the product state.
    active: (T + 1, D) bool whether the window ending at sample e counts for delay d.
    reward_by_mid: (V + 2,) float64 a tau state's step reward by its smallest sub-window mid.
    terminal_by_mid: (V + 2,) float64 the product learner's terminal reward by min_d M_d.
    objective_by_mid: (V + 2,) float64 the exact objective by min_d M_d.
    potential: (V + 2,) float64 the shaping potential of one M_d (phi's value clipped to its
        range); the state's potential is the mean over d, 0 after the last sample.

    The product state's tables are empty (shape (0, 0) or (0,)) for the tau states, and the
    window lookup's for the product state.
    """

    ip: IntArray
    fp: Array
    succ: IntArray
    cum: Array
    prob: Array
    hcodes: IntArray
    hid: IntArray
    trans: IntArray
    tmids: IntArray
    position: IntArray
    ahead: IntArray
    active: NDArray[np.bool_]
    reward_by_mid: Array
    terminal_by_mid: Array
    objective_by_mid: Array
    potential: Array
