"""The exact objective's one rule, compiled: how M_0..M_delta take in phi's value on one more
window (stlc.compiler.exact has the objective it belongs to).

M_d is the running max (outer F) or min (outer G) of phi's value over the windows that count
for delay d so far. Under G the objective is min_d M_d, the minimum over every window that
counts for some delay, so that running minimum is a sufficient statistic: every M_d that has
started holds it, which merges product states with the same future. The values are generic:
the kernels fold mids (int64 ids of phi's values, stlc.mdp.layout), the stream tracker
(stlc.monitor.product.ProductTracker) folds phi's float values, with the same code.
"""

from numba import njit

from stlc.kernel_cache import drop_stale_caches


@njit(cache=True, inline="always")
def fold(m, value, active, e, maximum, top):
    """M after the window ending at sample e with phi's value `value`, in place.

    Parameters
    ----------
    m : (D,) array of M_0..M_delta, updated in place (mids or values; unstarted: the bottom
        value under F, `top` under G).
    value : phi's value (or mid) on the window ending at sample e.
    active : (T + 1, D) bool, whether the window ending at sample e counts for delay d.
    e : the sample the window ends at.
    maximum : True for an outer F (running maxima), False for G (running minima).
    top : a value above every value of phi (+inf, or the largest mid V + 1).

    Returns
    -------
    min_d M_d, the objective's argument (M_d unstarted under G count as `top`).
    """
    low = top
    for d in range(m.shape[0]):
        if active[e, d] and ((value > m[d]) if maximum else (value < m[d])):
            m[d] = value
        if m[d] < low:
            low = m[d]
    if not maximum:  # every started M_d holds the running minimum over all delays
        for d in range(m.shape[0]):
            if m[d] != top:
                m[d] = low
    return low


@njit(cache=True, inline="always")
def start(m, value, active, maximum, bottom, top):
    """M after the first sample: every M_d unstarted (`bottom` under F, `top` under G), then
    the windows ending at sample 0, which read only s_0 (value `value`), folded in. Parameters
    as `fold`'s; returns min_d M_d."""
    for d in range(m.shape[0]):
        m[d] = bottom if maximum else top
    return fold(m, value, active, 0, maximum, top)


drop_stale_caches(__name__)
