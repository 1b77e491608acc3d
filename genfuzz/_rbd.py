r"""Compiled rigid-body dynamics of a fixed-base chain of 1-DOF joints (numba, cached).

The articulated-body algorithm (ABA, q̈ = M⁻¹(τ − Cq̇ − G)) and the
recursive Newton–Euler algorithm (RNEA, τ = Mq̈ + Cq̇ + G) of Featherstone,
in Pinocchio's conventions (spatial vectors ordered linear then angular,
joint placements parent → joint, inertias in the joint frame), on the arrays
of :meth:`genfuzz.robot.Robot.kernel_model`. They exist so that a whole
closed-loop simulation can run as compiled code; Pinocchio stays the
reference (tested equal to ``pin.aba`` / ``pin.rnea`` to 1e-10).

Model arrays (N joints, in Pinocchio's order, parents before children):

- ``parent`` (N,) int64: index of the parent joint, −1 for the base;
- ``kind`` (N,) int64: 0 revolute (or continuous, by its angle), 1 prismatic;
- ``axis`` (N, 3): joint axis in the joint frame;
- ``rot0`` (N, 3, 3), ``pos0`` (N, 3): the joint placement in its parent;
- ``inertia`` (N, 6, 6): spatial inertia of each body in its joint frame;
- ``armature`` (N,): rotor inertia added to the joint-space diagonal;
- ``gravity`` (3,): gravity [m/s²].

``mats``, ``vecs``, ``rots`` are scratch from :func:`workspace`, so that no
call allocates.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_jit = nb.njit(cache=True, nogil=True)


def workspace(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch for :func:`aba` and :func:`rnea`: (3, N, 6, 6), (N, 8, 6), (N, 3, 3)."""
    return np.zeros((3, n, 6, 6)), np.zeros((n, 8, 6)), np.zeros((n, 3, 3))


@_jit
def _transform(kind, axis, rot0, pos0, qi, rot, pos):  # type: ignore[no-untyped-def]
    """Pose (rot, pos) of the joint frame in its parent at coordinate qi."""
    if kind == 0:
        s, c = np.sin(qi), np.cos(qi)
        ax, ay, az = axis[0], axis[1], axis[2]
        t = 1.0 - c
        # Rodrigues: R_J = I + s [a]x + (1 − c) [a]x²
        rj00 = c + t * ax * ax
        rj01 = t * ax * ay - s * az
        rj02 = t * ax * az + s * ay
        rj10 = t * ax * ay + s * az
        rj11 = c + t * ay * ay
        rj12 = t * ay * az - s * ax
        rj20 = t * ax * az - s * ay
        rj21 = t * ay * az + s * ax
        rj22 = c + t * az * az
        for i in range(3):
            a0, a1, a2 = rot0[i, 0], rot0[i, 1], rot0[i, 2]
            rot[i, 0] = a0 * rj00 + a1 * rj10 + a2 * rj20
            rot[i, 1] = a0 * rj01 + a1 * rj11 + a2 * rj21
            rot[i, 2] = a0 * rj02 + a1 * rj12 + a2 * rj22
            pos[i] = pos0[i]
    else:
        for i in range(3):
            rot[i, 0], rot[i, 1], rot[i, 2] = rot0[i, 0], rot0[i, 1], rot0[i, 2]
            pos[i] = pos0[i] + qi * (
                rot0[i, 0] * axis[0] + rot0[i, 1] * axis[1] + rot0[i, 2] * axis[2]
            )


@_jit
def _motion_to_child(rot, pos, m, out):  # type: ignore[no-untyped-def]
    """Out = X m: a motion (v, ω) at the parent origin, seen in the child frame."""
    v0 = m[0] + m[4] * pos[2] - m[5] * pos[1]  # v + ω × p
    v1 = m[1] + m[5] * pos[0] - m[3] * pos[2]
    v2 = m[2] + m[3] * pos[1] - m[4] * pos[0]
    w0, w1, w2 = m[3], m[4], m[5]
    for i in range(3):
        out[i] = rot[0, i] * v0 + rot[1, i] * v1 + rot[2, i] * v2
        out[3 + i] = rot[0, i] * w0 + rot[1, i] * w1 + rot[2, i] * w2


@_jit
def _force_to_parent(rot, pos, f, out):  # type: ignore[no-untyped-def]
    """Out += Xᵀ f: a force (f, n) in the child frame, added at the parent origin."""
    f0 = rot[0, 0] * f[0] + rot[0, 1] * f[1] + rot[0, 2] * f[2]
    f1 = rot[1, 0] * f[0] + rot[1, 1] * f[1] + rot[1, 2] * f[2]
    f2 = rot[2, 0] * f[0] + rot[2, 1] * f[1] + rot[2, 2] * f[2]
    n0 = rot[0, 0] * f[3] + rot[0, 1] * f[4] + rot[0, 2] * f[5]
    n1 = rot[1, 0] * f[3] + rot[1, 1] * f[4] + rot[1, 2] * f[5]
    n2 = rot[2, 0] * f[3] + rot[2, 1] * f[4] + rot[2, 2] * f[5]
    out[0] += f0
    out[1] += f1
    out[2] += f2
    out[3] += n0 + pos[1] * f2 - pos[2] * f1  # n + p × f
    out[4] += n1 + pos[2] * f0 - pos[0] * f2
    out[5] += n2 + pos[0] * f1 - pos[1] * f0


@_jit
def _motion_matrix(rot, pos, x):  # type: ignore[no-untyped-def]
    """The 6×6 motion transform X (parent → child) of pose (rot, pos)."""
    for i in range(6):
        for j in range(6):
            x[i, j] = 0.0
    for i in range(3):
        for j in range(3):
            x[i, j] = rot[j, i]
            x[3 + i, 3 + j] = rot[j, i]
    # −Rᵀ [p]x in the upper right block
    for i in range(3):
        r0, r1, r2 = rot[0, i], rot[1, i], rot[2, i]
        x[i, 3] = r2 * pos[1] - r1 * pos[2]
        x[i, 4] = r0 * pos[2] - r2 * pos[0]
        x[i, 5] = r1 * pos[0] - r0 * pos[1]


@_jit
def _cross_motion(v, m, out):  # type: ignore[no-untyped-def]
    """Out = v ×ₘ m (spatial motion cross product)."""
    out[0] = v[4] * m[2] - v[5] * m[1] + v[1] * m[5] - v[2] * m[4]
    out[1] = v[5] * m[0] - v[3] * m[2] + v[2] * m[3] - v[0] * m[5]
    out[2] = v[3] * m[1] - v[4] * m[0] + v[0] * m[4] - v[1] * m[3]
    out[3] = v[4] * m[5] - v[5] * m[4]
    out[4] = v[5] * m[3] - v[3] * m[5]
    out[5] = v[3] * m[4] - v[4] * m[3]


@_jit
def _cross_force_add(v, f, out):  # type: ignore[no-untyped-def]
    """Out += v ×* f (spatial force cross product)."""
    out[0] += v[4] * f[2] - v[5] * f[1]
    out[1] += v[5] * f[0] - v[3] * f[2]
    out[2] += v[3] * f[1] - v[4] * f[0]
    out[3] += v[4] * f[5] - v[5] * f[4] + v[1] * f[2] - v[2] * f[1]
    out[4] += v[5] * f[3] - v[3] * f[5] + v[2] * f[0] - v[0] * f[2]
    out[5] += v[3] * f[4] - v[4] * f[3] + v[0] * f[1] - v[1] * f[0]


@_jit
def _subspace(kind, axis, s):  # type: ignore[no-untyped-def]
    for i in range(6):
        s[i] = 0.0
    off = 3 if kind == 0 else 0
    s[off], s[off + 1], s[off + 2] = axis[0], axis[1], axis[2]


@_jit
def aba(
    parent: np.ndarray,
    kind: np.ndarray,
    axis: np.ndarray,
    rot0: np.ndarray,
    pos0: np.ndarray,
    inertia: np.ndarray,
    armature: np.ndarray,
    gravity: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    tau: np.ndarray,
    mats: np.ndarray,
    vecs: np.ndarray,
    rots: np.ndarray,
    ddq: np.ndarray,
) -> None:
    """q̈ = M⁻¹(τ − C q̇ − G) by ABA, into ``ddq`` (N,)."""
    n = parent.shape[0]
    ia = mats[0]  # articulated inertias (N, 6, 6)
    xm = mats[1]  # motion transforms parent → joint (N, 6, 6)
    # vecs rows: 0 v, 1 c, 2 pA, 3 S, 4 U, 5 a, 6 scratch, 7 pos
    for i in range(n):
        rot, pos = rots[i], vecs[i, 7]
        _transform(kind[i], axis[i], rot0[i], pos0[i], q[i], rot, pos)
        _motion_matrix(rot, pos, xm[i])
        v, c, pa, s = vecs[i, 0], vecs[i, 1], vecs[i, 2], vecs[i, 3]
        _subspace(kind[i], axis[i], s)
        p = parent[i]
        if p >= 0:
            _motion_to_child(rot, pos, vecs[p, 0], v)
        else:
            for k in range(6):
                v[k] = 0.0
        vj = vecs[i, 6]
        for k in range(6):
            vj[k] = s[k] * dq[i]
            v[k] += vj[k]
        _cross_motion(v, vj, c)
        inert = inertia[i]
        for r in range(6):
            acc = 0.0
            for k in range(6):
                ia[i, r, k] = inert[r, k]
                acc += inert[r, k] * v[k]
            vj[r] = acc  # I v
        for k in range(6):
            pa[k] = 0.0
        _cross_force_add(v, vj, pa)
    u_all = ddq  # u_i kept in ddq until the forward pass
    d_all = vecs[:, 6, 0]  # D_i
    for i in range(n - 1, -1, -1):
        s, u, pa, c = vecs[i, 3], vecs[i, 4], vecs[i, 2], vecs[i, 1]
        iai = ia[i]
        for r in range(6):
            acc = 0.0
            for k in range(6):
                acc += iai[r, k] * s[k]
            u[r] = acc  # U = IA S
        d = armature[i]
        sp = 0.0
        for k in range(6):
            d += s[k] * u[k]
            sp += s[k] * pa[k]
        ui = tau[i] - sp
        u_all[i] = ui
        d_all[i] = d
        p = parent[i]
        if p < 0:
            continue
        # Ia = IA − U Uᵀ / D, pa' = pA + Ia c + U u / D, then to the parent.
        for r in range(6):
            for k in range(6):
                iai[r, k] -= u[r] * u[k] / d
        pa2 = vecs[i, 5]
        for r in range(6):
            acc = pa[r] + u[r] * ui / d
            for k in range(6):
                acc += iai[r, k] * c[k]
            pa2[r] = acc
        x = xm[i]
        iap = ia[p]
        y = mats[2, i]
        for r in range(6):  # Y = Ia X
            for k in range(6):
                acc = 0.0
                for b in range(6):
                    acc += iai[r, b] * x[b, k]
                y[r, k] = acc
        for r in range(6):  # IA_p += Xᵀ Y
            for k in range(6):
                acc = 0.0
                for a in range(6):
                    acc += x[a, r] * y[a, k]
                iap[r, k] += acc
        pap = vecs[p, 2]
        for r in range(6):
            acc = 0.0
            for a in range(6):
                acc += x[a, r] * pa2[a]
            pap[r] += acc
    for i in range(n):
        s, u, c, a = vecs[i, 3], vecs[i, 4], vecs[i, 1], vecs[i, 5]
        p = parent[i]
        x = xm[i]
        d = d_all[i]
        for r in range(6):
            acc = c[r]
            if p >= 0:
                for k in range(6):
                    acc += x[r, k] * vecs[p, 5, k]
            else:
                for k in range(3):
                    acc -= x[r, k] * gravity[k]  # a_base = −g (linear)
            a[r] = acc
        ua = 0.0
        for k in range(6):
            ua += u[k] * a[k]
        qdd = (u_all[i] - ua) / d
        ddq[i] = qdd
        for k in range(6):
            a[k] += s[k] * qdd


@_jit
def rnea(
    parent: np.ndarray,
    kind: np.ndarray,
    axis: np.ndarray,
    rot0: np.ndarray,
    pos0: np.ndarray,
    inertia: np.ndarray,
    armature: np.ndarray,
    gravity: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    vecs: np.ndarray,
    rots: np.ndarray,
    tau: np.ndarray,
) -> None:
    """τ = M q̈ + C q̇ + G (+ armature q̈) by RNEA, into ``tau`` (N,)."""
    n = parent.shape[0]
    # vecs rows: 0 v, 1 a, 2 f, 3 S, 6 scratch, 7 pos
    for i in range(n):
        rot, pos = rots[i], vecs[i, 7]
        _transform(kind[i], axis[i], rot0[i], pos0[i], q[i], rot, pos)
        v, a, f, s, vj = vecs[i, 0], vecs[i, 1], vecs[i, 2], vecs[i, 3], vecs[i, 6]
        _subspace(kind[i], axis[i], s)
        p = parent[i]
        if p >= 0:
            _motion_to_child(rot, pos, vecs[p, 0], v)
            _motion_to_child(rot, pos, vecs[p, 1], a)
        else:
            for k in range(6):
                v[k] = 0.0
                vj[k] = 0.0
            for k in range(3):
                vj[k] = -gravity[k]
            _motion_to_child(rot, pos, vj, a)
        for k in range(6):
            vj[k] = s[k] * dq[i]
            v[k] += vj[k]
        _cross_motion(v, vj, f)  # c = v × S q̇ (f as scratch)
        for k in range(6):
            a[k] += s[k] * ddq[i] + f[k]
        inert = inertia[i]
        for r in range(6):
            acc_a = 0.0
            acc_v = 0.0
            for k in range(6):
                acc_a += inert[r, k] * a[k]
                acc_v += inert[r, k] * v[k]
            f[r] = acc_a
            vj[r] = acc_v
        _cross_force_add(v, vj, f)  # f = I a + v ×* I v
    for i in range(n - 1, -1, -1):
        s, f = vecs[i, 3], vecs[i, 2]
        acc = armature[i] * ddq[i]
        for k in range(6):
            acc += s[k] * f[k]
        tau[i] = acc
        p = parent[i]
        if p >= 0:
            _force_to_parent(rots[i], vecs[i, 7], f, vecs[p, 2])


@_jit
def point_mass_inertia(mass: float, point: np.ndarray, out: np.ndarray) -> None:
    """Out += the spatial inertia (6, 6) of a point mass [kg] at ``point`` [m]."""
    px, py, pz = point[0], point[1], point[2]
    # [p]x
    cx = np.array([[0.0, -pz, py], [pz, 0.0, -px], [-py, px, 0.0]])
    for i in range(3):
        out[i, i] += mass
        for j in range(3):
            out[i, 3 + j] -= mass * cx[i, j]
            out[3 + i, j] += mass * cx[i, j]
            acc = 0.0
            for k in range(3):
                acc += cx[i, k] * cx[k, j]
            out[3 + i, 3 + j] -= mass * acc
