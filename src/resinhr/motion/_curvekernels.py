"""Compiled construction of automatic-Bezier curves (numba): one pass instead of ~60 numpy calls.

``compile_auto`` does what ``tangents.auto_handles`` + ``CurveSet.build`` + the closed-form extremes
of ``CurveSet`` do for a timeline of plain keys (Choregraphe's automatic handles, every segment
time-linear), with the same formulas in the same order; ``CurveSet.build`` stays the reference and
the general path (explicit handles, linear interpolation), and a test holds the two together. The
verifier compiles a new timeline every time a plan is checked, and for a 5 s, 26-joint timeline the
numpy calls' fixed costs were a third of its 1 ms budget.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def compile_auto(times: np.ndarray, angles: np.ndarray, starts: np.ndarray) -> tuple:  # pragma: no cover - compiled
    """Segments of the curves through concatenated points (each curve's t = 0 start, then keys).

    Returns t0, t1, ca (S, 4), ct (S, 4), time_linear, poly (4, S), angle extremes (4, S: min, its
    u, max, its u) and the time-linear derivative extremes (6, S: |v| max, u, |acc| max, u,
    |jerk|, u).
    """
    n_curves = len(starts) - 1
    P = len(times)
    S = P - n_curves
    # automatic handles [left dt, left da, right dt, right da] per point (tangents.auto_handles)
    h = np.zeros((P, 4))
    for c in range(n_curves):
        a, b = starts[c], starts[c + 1]
        for i in range(a, b):
            first = i == a
            last = i == b - 1
            dt = times[i + 1] - times[i] if not last else 0.0
            da = angles[i + 1] - angles[i] if not last else 0.0
            dtp = times[i] - times[i - 1] if not first else 0.0
            dap = angles[i] - angles[i - 1] if not first else 0.0
            slope = 0.0
            if not first and not last and dap * da > 0.0:
                mean = (dap + da) / (dtp + dt)
                bound = min(3.0 * abs(dap) / dtp, 3.0 * abs(da) / dt)
                slope = np.sign(mean) * min(abs(mean), bound)
            h[i, 0] = 0.0 if first else -dtp / 3.0
            h[i, 1] = h[i, 0] * slope
            h[i, 2] = 0.0 if last else dt / 3.0
            h[i, 3] = h[i, 2] * slope
    t0 = np.empty(S)
    t1 = np.empty(S)
    ca = np.empty((S, 4))
    ct = np.empty((S, 4))
    linear = np.empty(S, dtype=np.bool_)
    poly = np.empty((4, S))
    ext = np.empty((4, S))
    dext = np.zeros((6, S))
    s = 0
    for c in range(n_curves):
        for i0 in range(starts[c], starts[c + 1] - 1):
            i1 = i0 + 1
            iv = times[i1] - times[i0]
            # sanitize_time_handles: each within [1 %, 99 %] of the interval, their sum <= 99 %
            r = min(max(h[i0, 2], 0.01 * iv), 0.99 * iv)
            lt = min(max(-h[i1, 0], 0.01 * iv), 0.99 * iv)
            tot = r + lt
            if tot > 0.99 * iv:
                k = 0.99 * iv / max(tot, 1e-300)
                r *= k
                lt *= k
            p0, p1, p2, p3 = angles[i0], angles[i0] + h[i0, 3], angles[i1] + h[i1, 1], angles[i1]
            q0, q1, q2, q3 = times[i0], times[i0] + r, times[i1] - lt, times[i1]
            ca[s, 0] = p0
            ca[s, 1] = -3.0 * p0 + 3.0 * p1
            ca[s, 2] = 3.0 * p0 - 6.0 * p1 + 3.0 * p2
            ca[s, 3] = -p0 + 3.0 * p1 - 3.0 * p2 + p3
            ct[s, 0] = q0
            ct[s, 1] = -3.0 * q0 + 3.0 * q1
            ct[s, 2] = 3.0 * q0 - 6.0 * q1 + 3.0 * q2
            ct[s, 3] = -q0 + 3.0 * q1 - 3.0 * q2 + q3
            span = max(ct[s, 1], 1e-12)
            linear[s] = abs(ct[s, 2]) <= 1e-9 * span and abs(ct[s, 3]) <= 1e-9 * span
            t0[s] = q0
            t1[s] = q3
            inv = 1.0 / max(iv, 1e-12)
            poly[0, s] = ca[s, 0]
            poly[1, s] = ca[s, 1] * inv
            poly[2, s] = ca[s, 2] * inv * inv
            poly[3, s] = ca[s, 3] * inv * inv * inv
            # angle extremes: u in {0, 1} and the roots of da/du in (0, 1), the first of equals wins
            c1, c2, c3 = ca[s, 1], ca[s, 2], ca[s, 3]
            qa, qb, qc = 3.0 * c3, 2.0 * c2, c1
            disc = qb * qb - 4.0 * qa * qc
            safe = np.sqrt(disc) if disc >= 0 else 0.0
            if abs(qa) > 1e-15:
                r1 = (-qb + safe) / (2.0 * qa)
                r2 = (-qb - safe) / (2.0 * qa)
            else:
                r1 = -qc / qb if abs(qb) > 1e-15 else 0.0
                r2 = 0.0
            u1 = r1 if (disc >= 0 and 0.0 < r1 < 1.0) else 0.0
            u2 = r2 if (disc >= 0 and 0.0 < r2 < 1.0) else 0.0
            lo_v, lo_u, hi_v, hi_u = np.inf, 0.0, -np.inf, 0.0
            for u in (0.0, 1.0, u1, u2):
                v = p0 + u * (c1 + u * (c2 + u * c3))
                if v < lo_v:
                    lo_v, lo_u = v, u
                if v > hi_v:
                    hi_v, hi_u = v, u
            ext[0, s], ext[1, s], ext[2, s], ext[3, s] = lo_v, lo_u, hi_v, hi_u
            # derivative extremes of a cubic in local time (valid where the segment is time-linear)
            d1, d2, d3 = poly[1, s], poly[2, s], poly[3, s]
            dur = q3 - q0
            tv = -d2 / (3.0 * d3) if abs(d3) > 1e-300 else 0.0
            if not (tv > 0.0 and tv < dur):
                tv = 0.0
            v0 = abs(d1)
            v1 = abs(d1 + dur * (2.0 * d2 + 3.0 * dur * d3))
            vv = abs(d1 + tv * (2.0 * d2 + 3.0 * tv * d3))
            vmax = max(max(v0, v1), vv)
            dext[0, s] = vmax
            dext[1, s] = 0.0 if vmax == v0 else (1.0 if vmax == v1 else tv / max(dur, 1e-300))
            a0, a1 = abs(2.0 * d2), abs(2.0 * d2 + 6.0 * d3 * dur)
            dext[2, s] = max(a0, a1)
            dext[3, s] = 0.0 if a0 >= a1 else 1.0
            dext[4, s] = abs(6.0 * d3)
            s += 1
    return t0, t1, ca, ct, linear, poly, ext, dext
