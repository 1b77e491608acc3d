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
_jit_inline = nb.njit(cache=True, nogil=True, inline="always")


def workspace(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch for :func:`aba` and :func:`rnea`: (3, N, 6, 6), (N, 8, 6), (N, 3, 3)."""
    return np.zeros((3, n, 6, 6)), np.zeros((n, 8, 6)), np.zeros((n, 3, 3))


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


@_jit_inline
def _pose(kind, axis, rot0, pos0, i, qi, rots, vecs):  # type: ignore[no-untyped-def]
    """rots[i], vecs[i, 7, :3]: pose of joint frame i in its parent at qi."""
    ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
    if kind[i] == 0:
        s, c = np.sin(qi), np.cos(qi)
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
        for r in range(3):
            a0, a1, a2 = rot0[i, r, 0], rot0[i, r, 1], rot0[i, r, 2]
            rots[i, r, 0] = a0 * rj00 + a1 * rj10 + a2 * rj20
            rots[i, r, 1] = a0 * rj01 + a1 * rj11 + a2 * rj21
            rots[i, r, 2] = a0 * rj02 + a1 * rj12 + a2 * rj22
            vecs[i, 7, r] = pos0[i, r]
    else:
        for r in range(3):
            rots[i, r, 0], rots[i, r, 1], rots[i, r, 2] = (
                rot0[i, r, 0],
                rot0[i, r, 1],
                rot0[i, r, 2],
            )
            vecs[i, 7, r] = pos0[i, r] + qi * (
                rot0[i, r, 0] * ax + rot0[i, r, 1] * ay + rot0[i, r, 2] * az
            )


@_jit_inline
def _xmatrix(i, rots, vecs, mats):  # type: ignore[no-untyped-def]
    """mats[1, i] = X = [[Rᵀ, −Rᵀ[p]x], [0, Rᵀ]], the motion transform parent → joint i."""
    px, py, pz = vecs[i, 7, 0], vecs[i, 7, 1], vecs[i, 7, 2]
    for r in range(3):
        r0, r1, r2 = rots[i, 0, r], rots[i, 1, r], rots[i, 2, r]
        for k in range(3):
            mats[1, i, r, k] = rots[i, k, r]
            mats[1, i, 3 + r, 3 + k] = rots[i, k, r]
            mats[1, i, 3 + r, k] = 0.0
        mats[1, i, r, 3] = r2 * py - r1 * pz
        mats[1, i, r, 4] = r0 * pz - r2 * px
        mats[1, i, r, 5] = r1 * px - r0 * py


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
    # mats[0] articulated inertias, mats[1] X (parent → joint), mats[2] scratch
    # vecs[i]: 0 v, 1 c, 2 pA, 3 U, 4 a, 5 pa', 6 (D, u), 7 p
    for i in range(n):
        _pose(kind, axis, rot0, pos0, i, q[i], rots, vecs)
        _xmatrix(i, rots, vecs, mats)
        p = parent[i]
        for r in range(6):
            acc = 0.0
            if p >= 0:
                for k in range(6):
                    acc += mats[1, i, r, k] * vecs[p, 0, k]
            vecs[i, 0, r] = acc
        # v += S q̇; c = v ×ₘ S q̇ (S q̇ is (0, a q̇) or (a q̇, 0))
        sx, sy, sz = axis[i, 0] * dq[i], axis[i, 1] * dq[i], axis[i, 2] * dq[i]
        if kind[i] == 0:
            vecs[i, 0, 3] += sx
            vecs[i, 0, 4] += sy
            vecs[i, 0, 5] += sz
            v0, v1, v2 = vecs[i, 0, 0], vecs[i, 0, 1], vecs[i, 0, 2]
            w0, w1, w2 = vecs[i, 0, 3], vecs[i, 0, 4], vecs[i, 0, 5]
            vecs[i, 1, 0] = v1 * sz - v2 * sy
            vecs[i, 1, 1] = v2 * sx - v0 * sz
            vecs[i, 1, 2] = v0 * sy - v1 * sx
            vecs[i, 1, 3] = w1 * sz - w2 * sy
            vecs[i, 1, 4] = w2 * sx - w0 * sz
            vecs[i, 1, 5] = w0 * sy - w1 * sx
        else:
            vecs[i, 0, 0] += sx
            vecs[i, 0, 1] += sy
            vecs[i, 0, 2] += sz
            w0, w1, w2 = vecs[i, 0, 3], vecs[i, 0, 4], vecs[i, 0, 5]
            vecs[i, 1, 0] = w1 * sz - w2 * sy
            vecs[i, 1, 1] = w2 * sx - w0 * sz
            vecs[i, 1, 2] = w0 * sy - w1 * sx
            vecs[i, 1, 3] = 0.0
            vecs[i, 1, 4] = 0.0
            vecs[i, 1, 5] = 0.0
        # IA = I, pA = v ×* (I v)
        for r in range(6):  # I v into vecs[i, 5] (scratch here)
            acc = 0.0
            for k in range(6):
                mats[0, i, r, k] = inertia[i, r, k]
                acc += inertia[i, r, k] * vecs[i, 0, k]
            vecs[i, 5, r] = acc
        h0, h1, h2 = vecs[i, 5, 0], vecs[i, 5, 1], vecs[i, 5, 2]
        h3, h4, h5 = vecs[i, 5, 3], vecs[i, 5, 4], vecs[i, 5, 5]
        v0, v1, v2 = vecs[i, 0, 0], vecs[i, 0, 1], vecs[i, 0, 2]
        w0, w1, w2 = vecs[i, 0, 3], vecs[i, 0, 4], vecs[i, 0, 5]
        vecs[i, 2, 0] = w1 * h2 - w2 * h1
        vecs[i, 2, 1] = w2 * h0 - w0 * h2
        vecs[i, 2, 2] = w0 * h1 - w1 * h0
        vecs[i, 2, 3] = w1 * h5 - w2 * h4 + v1 * h2 - v2 * h1
        vecs[i, 2, 4] = w2 * h3 - w0 * h5 + v2 * h0 - v0 * h2
        vecs[i, 2, 5] = w0 * h4 - w1 * h3 + v0 * h1 - v1 * h0
    for i in range(n - 1, -1, -1):
        off = 3 if kind[i] == 0 else 0
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        for r in range(6):  # U = IA S
            vecs[i, 3, r] = (
                mats[0, i, r, off] * ax + mats[0, i, r, off + 1] * ay + mats[0, i, r, off + 2] * az
            )
        d = armature[i] + ax * vecs[i, 3, off] + ay * vecs[i, 3, off + 1] + az * vecs[i, 3, off + 2]
        u = tau[i] - (ax * vecs[i, 2, off] + ay * vecs[i, 2, off + 1] + az * vecs[i, 2, off + 2])
        vecs[i, 6, 0] = d
        vecs[i, 6, 1] = u
        p = parent[i]
        if p < 0:
            continue
        # Ia = IA − U Uᵀ / D; pa' = pA + Ia c + U u / D; to the parent.
        for r in range(6):
            ur = vecs[i, 3, r] / d
            for k in range(6):
                mats[0, i, r, k] -= ur * vecs[i, 3, k]
        for r in range(6):
            acc = vecs[i, 2, r] + vecs[i, 3, r] * u / d
            for k in range(6):
                acc += mats[0, i, r, k] * vecs[i, 1, k]
            vecs[i, 5, r] = acc
        for r in range(6):  # Y = Ia X
            for k in range(6):
                acc = 0.0
                for b in range(6):
                    acc += mats[0, i, r, b] * mats[1, i, b, k]
                mats[2, i, r, k] = acc
        for r in range(6):  # IA_p += Xᵀ Y, pA_p += Xᵀ pa'
            acc_p = 0.0
            for a in range(6):
                acc_p += mats[1, i, a, r] * vecs[i, 5, a]
            vecs[p, 2, r] += acc_p
            for k in range(6):
                acc = 0.0
                for a in range(6):
                    acc += mats[1, i, a, r] * mats[2, i, a, k]
                mats[0, p, r, k] += acc
    for i in range(n):
        p = parent[i]
        for r in range(6):
            acc = vecs[i, 1, r]
            if p >= 0:
                for k in range(6):
                    acc += mats[1, i, r, k] * vecs[p, 4, k]
            else:
                for k in range(3):
                    acc -= mats[1, i, r, k] * gravity[k]  # a_base = −g (linear)
            vecs[i, 4, r] = acc
        ua = 0.0
        for k in range(6):
            ua += vecs[i, 3, k] * vecs[i, 4, k]
        qdd = (vecs[i, 6, 1] - ua) / vecs[i, 6, 0]
        ddq[i] = qdd
        off = 3 if kind[i] == 0 else 0
        vecs[i, 4, off] += axis[i, 0] * qdd
        vecs[i, 4, off + 1] += axis[i, 1] * qdd
        vecs[i, 4, off + 2] += axis[i, 2] * qdd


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
        _pose(kind, axis, rot0, pos0, i, q[i], rots, vecs)
        rot, pos = rots[i], vecs[i, 7]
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
