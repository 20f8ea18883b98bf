"""Slow, obviously correct pure-Python references for the integer kernels (stumpy's naive.py)."""
from fractions import Fraction
import math


def ref_lookup_one(table, xq):
    """The integer lookup of one raw query, spelled out with Python integers.

    Brute-force nearest prototype by squared Euclidean distance, ties to the
    lowest index; d = x - w_c; acc_i = sum_j A_ij d_j; delta_i = floor(acc_i /
    2^s_i + 1/2) (exact rational arithmetic) or acc_i * 2^-s_i for s_i < 0;
    t_i = theta_ci + delta_i saturated to the code range, for each of the table's k joints
    (the rows of ``table.theta``; the paper's k = 3).
    """
    f = table.fmt
    top = (1 << f.r_w) - 1
    x = [min(max(int(v), 0), top) for v in xq]
    clamped = any(int(v) != c for v, c in zip(xq, x))
    w = table.w.tolist()
    best, bd = None, None
    for k, wk in enumerate(w):
        d2 = sum((x[a] - wk[a]) ** 2 for a in range(3))
        if bd is None or d2 < bd:
            best, bd = k, d2
    d = [x[a] - w[best][a] for a in range(3)]
    out, sat = [], False
    for i in range(len(table.theta[best])):
        acc = sum(int(table.A[best, i, j]) * d[j] for j in range(3))
        s = f.gain_shift[i]
        if s > 0:
            delta = math.floor(Fraction(acc, 1 << s) + Fraction(1, 2))
        elif s == 0:
            delta = acc
        else:
            delta = acc * (1 << -s)
        t = int(table.theta[best, i]) + delta
        tmax = f.joints[i].code_max
        if t < 0 or t > tmax:
            sat = True
        out.append(min(max(t, 0), tmax))
    return out, (1 if clamped else 0) | (2 if sat else 0), best
