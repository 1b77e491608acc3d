"""The closed loop of :func:`genfuzz.simulate` as compiled code (numba, cached).

Used by ``simulate`` when every part of the run has a compiled counterpart:
the controller is an :class:`~genfuzz.AdaptiveFuzzyISMC` (``fast=True``) or a
:class:`~genfuzz.ComputedTorque`, unmodified; the reference a
:class:`~genfuzz.Sinusoid`. Everything else (other controllers or
references, subclasses) runs the Python loop of ``sim.py``, which stays the
reference: same order of operations, so the same samples to rounding (tested).

The loop runs in chunks (for the progress callback and Ctrl-C) and returns
to Python when a fuzzy rule fires for the first time, so that its
consequents are created (and initialised by a prior) by the Python API.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from . import _rbd
from .controllers import _kernels as ck

_jit = nb.njit(cache=True, nogil=True)
_jit_inline = nb.njit(cache=True, nogil=True, inline="always")

#: Loop status codes.
DONE, NEED_F, NEED_M, BAD_TAU, BAD_STATE, RUNAWAY = 0, 1, 2, 3, 4, 5


@_jit_inline
def _interp(x, xp, fp, lo, hi):  # type: ignore[no-untyped-def]
    """np.interp(x, xp[lo:hi], fp[lo:hi]) for one x (held beyond the ends)."""
    if x <= xp[lo]:
        return fp[lo]
    if x >= xp[hi - 1]:
        return fp[hi - 1]
    j = lo
    while xp[j + 1] <= x:
        j += 1
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[j]


@_jit_inline
def _set_time(t, pl_body, pl_off, pl_t, pl_m, pl_point, applied, nominal, inertia):  # type: ignore[no-untyped-def]
    """Plant.set_time: the payload masses of time t on the plant's inertias."""
    npl = pl_body.shape[0]
    if npl == 0:
        return
    same = True
    for p in range(npl):
        m = _interp(t, pl_t, pl_m, pl_off[p], pl_off[p + 1])
        if m != applied[p]:
            same = False
        applied[npl + p] = m
    if same:
        return
    for p in range(npl):
        b = pl_body[p]
        for r in range(6):
            for c in range(6):
                inertia[b, r, c] = nominal[b, r, c]
    for p in range(npl):
        m = applied[npl + p]
        applied[p] = m
        if m != 0.0:
            _rbd.point_mass_inertia(m, pl_point[p], inertia[pl_body[p]])


@_jit_inline
def _acc(pm, inertia, ws, unc, t, q, dq, tau, tmp, out):  # type: ignore[no-untyped-def]
    """Plant.acceleration: q̈ of the true plant (ABA) under τ − D(t, q̇)."""
    fv, fc, amp, om, ph, flags = unc
    n = q.shape[0]
    for i in range(n):
        if flags[0] or flags[1]:
            d = 0.0
            if flags[0]:
                d = fv[i] * dq[i] + fc[i] * np.sign(dq[i])
            if flags[1]:
                td = amp[i] * np.sin(om[i] * t + ph[i])
                d = td if not flags[0] else d + td
            tmp[i] = tau[i] - d
        else:
            tmp[i] = tau[i]
    _rbd.aba(
        pm[0], pm[1], pm[2], pm[3], pm[4], inertia, pm[5], pm[6], q, dq, tmp, ws[0], ws[1], ws[2],
        out,
    )  # fmt: skip


@_jit
def _advance(pm, inertia, ws, unc, pay, t, q, dq, tau, h, substeps, euler, sc):  # type: ignore[no-untyped-def]
    """The plant over one controller period: ``substeps`` RK4 (or Euler) steps."""
    pl_body, pl_off, pl_t, pl_m, pl_point, applied, nominal = pay
    n = q.shape[0]
    tmp, a1, a2, a3, a4, q2, v2, q3, v3, q4, v4 = sc
    for sub in range(substeps):
        ts = t + sub * h
        _set_time(ts, pl_body, pl_off, pl_t, pl_m, pl_point, applied, nominal, inertia)
        if euler:
            _acc(pm, inertia, ws, unc, ts, q, dq, tau, tmp, a1)
            for i in range(n):
                dq[i] = dq[i] + h * a1[i]
                q[i] = q[i] + h * dq[i]
            continue
        hh = 0.5 * h
        _acc(pm, inertia, ws, unc, ts, q, dq, tau, tmp, a1)
        for i in range(n):
            q2[i] = q[i] + hh * dq[i]
            v2[i] = dq[i] + hh * a1[i]
        _acc(pm, inertia, ws, unc, ts + 0.5 * h, q2, v2, tau, tmp, a2)
        for i in range(n):
            q3[i] = q[i] + hh * v2[i]
            v3[i] = dq[i] + hh * a2[i]
        _acc(pm, inertia, ws, unc, ts + 0.5 * h, q3, v3, tau, tmp, a3)
        for i in range(n):
            q4[i] = q[i] + h * v3[i]
            v4[i] = dq[i] + h * a3[i]
        _acc(pm, inertia, ws, unc, ts + h, q4, v4, tau, tmp, a4)
        h6 = h / 6.0
        for i in range(n):
            qn = q[i] + h6 * (dq[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
            dq[i] = dq[i] + h6 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
            q[i] = qn


@_jit_inline
def _reference(ref, t, qd, dqd, ddqd):  # type: ignore[no-untyped-def]
    """Sinusoid.__call__: rows of ``ref`` are amplitude, ω, phase, offset, ramp."""
    ramp = ref[4, 0]
    r, dr, ddr = 1.0, 0.0, 0.0
    if ramp > 0.0 and t < ramp:  # the quintic smooth start of Sinusoid
        u = max(t, 0.0) / ramp
        r = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
        dr = 30.0 * u**2 * (1.0 - u) ** 2 / ramp
        ddr = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / ramp**2
    for i in range(qd.shape[0]):
        a, w = ref[0, i], ref[1, i]
        arg = w * t + ref[2, i]
        s, c = np.sin(arg), np.cos(arg)
        if r == 1.0 and dr == 0.0:
            qd[i] = ref[3, i] + a * s
            dqd[i] = a * w * c
            ddqd[i] = -a * w * w * s
        else:
            qd[i] = ref[3, i] + r * a * s
            dqd[i] = a * (dr * s + r * w * c)
            ddqd[i] = a * (ddr * s + 2.0 * dr * w * c - r * w * w * s)


@_jit_inline
def _after_control(k, t, q, dq, qd, dqd, tau_cmd, tau, limit, rec, info):  # type: ignore[no-untyped-def]
    """Saturation and recording of sample k; False if τ is not finite."""
    n = q.shape[0]
    for i in range(n):
        if not np.isfinite(tau_cmd[i]):
            return False
    saturated = False
    for i in range(n):
        v = tau_cmd[i]
        if info[1]:
            v = min(max(v, -limit[i]), limit[i])
            if v != tau_cmd[i]:
                saturated = True
        tau[i] = v
    if saturated:
        info[0] += 1
    if k % info[2]:  # only every info[2]-th sample is kept
        return True
    k //= info[2]
    rec[0][k] = t
    for i in range(n):
        rec[1][k, i] = q[i]
        rec[2][k, i] = dq[i]
        rec[3][k, i] = qd[i]
        rec[4][k, i] = dqd[i]
        rec[5][k, i] = tau[i]
        rec[6][k, i] = tau_cmd[i]
    return True


@_jit_inline
def _check_state(q, dq, runaway):  # type: ignore[no-untyped-def]
    for i in range(q.shape[0]):
        if not (np.isfinite(q[i]) and np.isfinite(dq[i])):
            return BAD_STATE
    for i in range(q.shape[0]):
        if abs(dq[i]) > runaway[i]:
            return RUNAWAY
    return DONE


@_jit
def run_afismc(  # type: ignore[no-untyped-def]
    k0, k1, dt, h, substeps, euler, q, dq, ie, ref, limit, runaway,
    pm, inertia, ws, unc, pay, sc, ctrl, fs, ms, rec, tel, info,
):  # fmt: skip
    """Steps k0 … k1 − 1 with the fuzzy controller; returns (status, k)."""
    gains, rho, scalars, m_law, x, s, a, tau_cmd = ctrl
    n = q.shape[0]
    qd, dqd, ddqd, e, de, tau = sc[11], sc[12], sc[13], sc[14], sc[15], sc[16]
    rk = (sc[0], sc[1], sc[2], sc[3], sc[4], sc[5], sc[6], sc[7], sc[8], sc[9], sc[10])
    fsum, msum = fs[12], ms[12]
    for k in range(k0, k1):
        t = k * dt
        _reference(ref, t, qd, dqd, ddqd)
        for i in range(n):
            e[i] = q[i] - qd[i]
            de[i] = dq[i] - dqd[i]
        status = ck.afismc_step(
            q, dq, ddqd, e, de, ie, gains, rho, scalars, m_law, dt, x, fs, ms, s, a, tau_cmd
        )
        if status == ck.F_NEW:
            return NEED_F, k
        if status == ck.M_NEW:
            return NEED_M, k
        for i in range(n):
            ie[i] += e[i] * dt
        if status < 0 or not _after_control(k, t, q, dq, qd, dqd, tau_cmd, tau, limit, rec, info):
            return BAD_TAU, k
        if k % info[2] == 0:
            kk = k // info[2]
            for i in range(n):
                tel[0][kk, i] = s[i]
                tel[1][kk, i] = rho[i]
                tel[2][kk, i] = np.sqrt(max(fsum[i], 0.0))
            for i in range(msum.shape[0]):
                tel[3][kk, i] = np.sqrt(max(msum[i], 0.0))
        _advance(pm, inertia, ws, unc, pay, t, q, dq, tau, h, substeps, euler, rk)
        status = _check_state(q, dq, runaway)
        if status != DONE:
            return status, k
    return DONE, k1


@_jit
def run_ctc(  # type: ignore[no-untyped-def]
    k0, k1, dt, h, substeps, euler, q, dq, ie, ref, limit, runaway,
    pm, inertia, ws, unc, pay, sc, ctrl, rec, info,
):  # fmt: skip
    """Steps k0 … k1 − 1 with computed torque on the nominal model; returns (status, k)."""
    kp, kv, cm, cws, tau_cmd = ctrl
    n = q.shape[0]
    qd, dqd, ddqd, e, de, tau, acc = sc[11], sc[12], sc[13], sc[14], sc[15], sc[16], sc[17]
    rk = (sc[0], sc[1], sc[2], sc[3], sc[4], sc[5], sc[6], sc[7], sc[8], sc[9], sc[10])
    cws1, cws2 = cws[1], cws[2]
    for k in range(k0, k1):
        t = k * dt
        _reference(ref, t, qd, dqd, ddqd)
        for i in range(n):
            e[i] = q[i] - qd[i]
            de[i] = dq[i] - dqd[i]
            acc[i] = ddqd[i] - kv[i] * de[i] - kp[i] * e[i]
        _rbd.rnea(
            cm[0], cm[1], cm[2], cm[3], cm[4], cm[5], cm[6], cm[7], q, dq, acc, cws1, cws2, tau_cmd
        )  # fmt: skip
        for i in range(n):
            ie[i] += e[i] * dt
        if not _after_control(k, t, q, dq, qd, dqd, tau_cmd, tau, limit, rec, info):
            return BAD_TAU, k
        _advance(pm, inertia, ws, unc, pay, t, q, dq, tau, h, substeps, euler, rk)
        status = _check_state(q, dq, runaway)
        if status != DONE:
            return status, k
    return DONE, k1


def model_tuple(km: dict[str, np.ndarray]) -> tuple[Any, ...]:
    """The arrays of ``Robot.kernel_model()`` but the inertias, as the loops take them."""
    return (
        km["parent"], km["kind"], km["axis"], km["rot0"], km["pos0"], km["armature"],
        km["gravity"],
    )  # fmt: skip
