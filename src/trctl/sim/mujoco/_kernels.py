"""Compiled per-sample work of the physics plant, straight from MuJoCo's arrays: the raw row
(``Plant.read``), the rolling-resistance moments (``Plant._update_resistance``) and the pose and rates
of one row (``Plant.sensors``, ``frames.pose_one``).

numpy's per-call cost on six wheels and a dozen contacts is several times the arithmetic, and the loop
does this work about 50 times per simulated second. The numpy code (``Plant.read_reference``,
``Plant._update_resistance_reference``, ``Plant.sensors_reference``, ``frames.pose_from_qroot``) is the
readable reference; ``tests/test_physics.py`` proves the kernels give its bits on drive states, so the
trajectory does not change. Each operation is the reference's, in its order (no fused multiply-add:
numba only contracts under ``fastmath``): the cross products, the contact-frame products summed from
zero like ``einsum``, the per-wheel sums in contact order like the reference's one-hot matrix product.
The rolling-resistance weights (``c_rr`` of the surfaces a wheel touches, weighted by its contact
normal forces) feed the physics, and BLAS sums a matrix-vector product in its own lane order: the
kernel gives them only where that order cannot matter (``crr_of_contacts``) and otherwise leaves
them to numpy's product.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def _jit(f):
    return njit(cache=True, nogil=True, error_model="numpy")(f)


@_jit
def wheel_of_contact(geom_wheel, g0, g1):
    """(wheel index or -1, wheel is geom1) of one contact from its two geom ids."""
    w0 = geom_wheel[g0]
    if w0 >= 0:
        return w0, True
    return geom_wheel[g1], False


@_jit
def resistance_contacts(ncon, con_geom, con_adr, efc_force, geom_wheel, geom_crr):
    """(one-hot wheel matrix (6, k), normal forces (k,), normal forces times the other geom's ``c_rr``
    (k,)) of the ``k`` active wheel-ground contacts, in contact order."""
    k = 0
    for c in range(ncon):
        w, _ = wheel_of_contact(geom_wheel, con_geom[c, 0], con_geom[c, 1])
        if w >= 0 and con_adr[c] >= 0:
            k += 1
    onehot = np.zeros((6, k))
    fn = np.empty(k)
    fc = np.empty(k)
    j = 0
    for c in range(ncon):
        g0, g1 = con_geom[c, 0], con_geom[c, 1]
        w, first = wheel_of_contact(geom_wheel, g0, g1)
        if w < 0 or con_adr[c] < 0:
            continue
        onehot[w, j] = 1.0
        f = efc_force[con_adr[c]]
        fn[j] = f
        fc[j] = f * geom_crr[g1 if first else g0]
        j += 1
    return onehot, fn, fc


@_jit
def resistance_moments(crr, sensordata, touch, qvel, v_drive, w0, xmat, wheel_body, R_w, xfrc):
    """Write ``-c_rr R_w N spin`` about each wheel's axle into ``xfrc`` (``mjData.xfrc_applied``)."""
    for i in range(6):
        s = qvel[v_drive[i]] / w0
        s = min(max(s, -1.0), 1.0)
        m = -(((R_w * crr[i]) * sensordata[touch[i]]) * s)
        b = wheel_body[i]
        xfrc[b, 3] = m * xmat[b, 1]
        xfrc[b, 4] = m * xmat[b, 4]
        xfrc[b, 5] = m * xmat[b, 7]


@_jit
def crr_weighted(w, num, crr):
    """``crr`` (6,): ``num / w`` where a wheel has contact normal force (``w > 0``), else 0."""
    for i in range(6):
        crr[i] = num[i] / w[i] if w[i] > 0 else 0.0


@_jit
def _same_any_order(t, n):
    """The sum of ``t[:n]`` (n <= 3) if every order of adding them gives the same bits, else NaN."""
    if n == 0:
        return 0.0
    if n == 1:
        return 0.0 + t[0]
    if n == 2:
        return t[0] + t[1]
    s = (t[0] + t[1]) + t[2]
    if s == t[0] + (t[1] + t[2]) and s == (t[0] + t[2]) + t[1]:
        return s
    return np.nan


@_jit
def crr_of_contacts(ncon, con_geom, con_adr, efc_force, geom_wheel, geom_crr, crr):
    """``crr`` (6,) weighted by each wheel's contact normal forces, as ``crr_weighted`` of the numpy
    products, or False (``crr`` untouched) where that cannot be had without BLAS. BLAS sums a wheel's
    terms in an order of its own, and zeros (the other wheels' terms) add nothing: with up to three
    nonzero finite terms whose every order of summing gives the same bits, that order does not
    matter; otherwise (four or more, an order-dependent three, or a non-finite force, which BLAS
    spreads to every wheel as 0 x inf) the caller takes BLAS's sums."""
    tw = np.empty((6, 3))
    tn = np.empty((6, 3))
    nz = np.zeros(6, dtype=np.int64)
    for c in range(ncon):
        g0, g1 = con_geom[c, 0], con_geom[c, 1]
        i, first = wheel_of_contact(geom_wheel, g0, g1)
        a = con_adr[c]
        if i < 0 or a < 0:
            continue
        f = efc_force[a]
        if not np.isfinite(f):
            return False
        if f == 0.0:
            continue
        if nz[i] == 3:
            return False
        tw[i, nz[i]] = f
        tn[i, nz[i]] = f * geom_crr[g1 if first else g0]
        nz[i] += 1
    w = np.empty(6)
    num = np.empty(6)
    for i in range(6):
        w[i] = _same_any_order(tw[i], nz[i])
        num[i] = _same_any_order(tn[i], nz[i])
        if np.isnan(w[i]) or np.isnan(num[i]):
            return False
    crr_weighted(w, num, crr)
    return True


@_jit
def resistance(
    ncon, con_geom, con_adr, efc_force, geom_wheel, geom_crr, mixed, crr,
    sensordata, touch, qvel, v_drive, w0, xmat, wheel_body, R_w, xfrc,
):  # fmt: skip
    """``crr_of_contacts`` (``mixed`` surfaces; else ``crr`` as it is) then ``resistance_moments``, in one
    call; False, with nothing written, where the caller must weight ``crr`` by BLAS first. The
    arguments that change every step come first (``Plant._rr_fixed`` holds the rest)."""
    if mixed and not crr_of_contacts(ncon, con_geom, con_adr, efc_force, geom_wheel, geom_crr, crr):
        return False
    resistance_moments(crr, sensordata, touch, qvel, v_drive, w0, xmat, wheel_body, R_w, xfrc)
    return True


@_jit
def pose_row(q, out):
    """``frames.pose_from_qroot`` of one free-joint row ``q`` (7,) into ``out``: O (trctl world, 3) then
    ``wd R_bd`` row-major (9): ``quat_to_matrix``'s arithmetic, ``C R C`` as the signs of ``C_MJ``
    with a zero made +0, as the matrix products make it."""
    w, x, y, z = q[3], q[4], q[5], q[6]
    out[0], out[1], out[2] = q[0], -q[1], -q[2]
    out[3] = 1 - 2 * (y * y + z * z)
    out[4] = -(2 * (x * y - w * z)) + 0.0
    out[5] = -(2 * (x * z + w * y)) + 0.0
    out[6] = -(2 * (x * y + w * z)) + 0.0
    out[7] = 1 - 2 * (x * x + z * z)
    out[8] = 2 * (y * z - w * x) + 0.0
    out[9] = -(2 * (x * z - w * y)) + 0.0
    out[10] = 2 * (y * z + w * x) + 0.0
    out[11] = 1 - 2 * (x * x + y * y)


@_jit
def sense_row(qroot, vroot, bias, out):
    """The decoded pose and rates of one raw row into ``out`` (18): ``pose_row`` (12), the gyro's
    body rates plus ``bias`` (3), O's velocity in body axes (3; ``R^T v`` summed from zero like
    ``einsum``)."""
    pose_row(qroot, out)
    out[12], out[13], out[14] = vroot[3] + bias[0], -vroot[4] + bias[1], -vroot[5] + bias[2]
    v0, v1, v2 = vroot[0], -vroot[1], -vroot[2]
    for i in range(3):
        out[15 + i] = ((0.0 + out[3 + i] * v0) + out[6 + i] * v1) + out[9 + i] * v2


@_jit
def read_row(
    row, t, ncon, con_geom, con_adr, con_frame, efc_force,
    lay, qpos, qvel, qfrc_actuator, idx, free, cvel, xpos, subtree_com, xmat, cfrc_int,
    geom_wheel, chassis_geom, wheel_body, chassis_body, R_w,
):  # fmt: skip
    """Fill the raw row (``raw.RAW``; ``lay``: the start column of each of its fields in order) from
    MuJoCo's state, as ``Plant.read_reference``; ``idx``: the joint addresses (``Plant._idx``). The
    arguments that change every step come first (``Plant._read_fixed`` holds the rest).
    ``mj_rnePostConstraint`` must have run (``cfrc_int``). False where a wheel contact's force or frame
    is not finite: the reference's one-hot product then spreads it to every wheel (0 x inf), and the
    caller takes the reference's row."""
    # state
    row[lay[0]] = t
    for j in range(7):
        row[lay[1] + j] = qpos[j]
    for j in range(6):
        row[lay[2] + j] = qvel[j]
    row[lay[3]] = qpos[idx[0]]
    row[lay[4]] = qpos[idx[1]]
    row[lay[5]] = qvel[idx[2]]
    for j in range(2):
        row[lay[6] + j] = qpos[idx[3 + j]]
        row[lay[7] + j] = qvel[idx[5 + j]]
    for j in range(6):
        row[lay[8] + j] = 0.0
    ns = idx[7]
    for j in range(ns):
        row[lay[8] + idx[8 + j]] = qpos[idx[8 + ns + j]]
    o = 8 + 2 * ns
    for i in range(6):
        row[lay[9] + i] = qpos[idx[o + i]]
        v = idx[o + 6 + i]
        row[lay[10] + i] = qvel[v]
        row[lay[11] + i] = 0.0 if free[i] else qfrc_actuator[v]
    # wheel centre velocities (com-based, MuJoCo axes), spin about the axle, hub loads
    vc = np.empty((6, 3))
    axle = np.empty((6, 3))
    for i in range(6):
        b = wheel_body[i]
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        rx = xpos[b, 0] - subtree_com[chassis_body, 0]
        ry = xpos[b, 1] - subtree_com[chassis_body, 1]
        rz = xpos[b, 2] - subtree_com[chassis_body, 2]
        vc[i, 0] = cvel[b, 3] + (wy * rz - wz * ry)
        vc[i, 1] = cvel[b, 4] + (wz * rx - wx * rz)
        vc[i, 2] = cvel[b, 5] + (wx * ry - wy * rx)
        ax, ay, az = xmat[b, 1], xmat[b, 4], xmat[b, 7]
        axle[i, 0], axle[i, 1], axle[i, 2] = ax, ay, az
        row[lay[16] + i] = ((wx * ax + wy * ay) + wz * az) * R_w
        h0, h1, h2 = cfrc_int[b, 3], cfrc_int[b, 4], cfrc_int[b, 5]
        row[lay[15] + i] = np.sqrt((h0 * h0 + h1 * h1) + h2 * h2)
    # contacts: per wheel, the total force and its normal part (world axes) and the normal force
    chassis = False
    per = np.zeros((6, 7))
    k = 0
    for c in range(ncon):
        g0, g1 = con_geom[c, 0], con_geom[c, 1]
        if g0 == chassis_geom or g1 == chassis_geom:
            chassis = True
        w, first = wheel_of_contact(geom_wheel, g0, g1)
        a = con_adr[c]
        if w < 0 or a < 0:
            continue
        k += 1
        sign = -1.0 if first else 1.0
        f0, f1, f2 = efc_force[a], efc_force[a + 1], efc_force[a + 2]
        if not (np.isfinite(f0) and np.isfinite(f1) and np.isfinite(f2)):
            return False
        for j in range(9):
            if not np.isfinite(con_frame[c, j]):
                return False
        s0, s1, s2 = f0 * sign, f1 * sign, f2 * sign
        for j in range(3):
            per[w, j] += ((0.0 + s0 * con_frame[c, j]) + s1 * con_frame[c, 3 + j]) + s2 * con_frame[c, 6 + j]
            per[w, 3 + j] += s0 * con_frame[c, j]
        per[w, 6] += f0
    row[lay[18]] = 1.0 if chassis else 0.0
    for i in range(6):
        if k == 0:
            row[lay[12] + i] = 0.0
            row[lay[13] + i] = 0.0
            row[lay[14] + i] = 0.0
            row[lay[17] + i] = np.nan
            continue
        t0, t1, t2 = per[i, 0], per[i, 1], per[i, 2]
        n0, n1, n2 = per[i, 3], per[i, 4], per[i, 5]
        g0, g1, g2 = t0 - n0, t1 - n1, t2 - n2
        row[lay[12] + i] = per[i, 6]
        row[lay[13] + i] = np.sqrt((g0 * g0 + g1 * g1) + g2 * g2)
        row[lay[14] + i] = np.sqrt((t0 * t0 + t1 * t1) + t2 * t2)
        # slip truth: the wheel centre's speed along the contact tangent (axle x normal)
        ax, ay, az = axle[i, 0], axle[i, 1], axle[i, 2]
        d0, d1, d2 = ay * n2 - az * n1, az * n0 - ax * n2, ax * n1 - ay * n0
        tn = np.sqrt((d0 * d0 + d1 * d1) + d2 * d2)
        ok = per[i, 6] > 1e-6
        vt = ((vc[i, 0] * d0 + vc[i, 1] * d1) + vc[i, 2] * d2) / (tn if ok else 1.0)
        row[lay[17] + i] = vt if ok and tn > 0 else np.nan
    return True
