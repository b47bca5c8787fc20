"""The fixed-step loop of docs/how-it-works.md section 2, written once in plain Python and compiled by numba.

:func:`run_loop` is plain scalar Python: it runs as written when given Python lists (the
reference loop, see :func:`run_loop_python`) and is compiled by numba (``cache=True``) for the
fast path :func:`compiled_loop`; both execute the same operations in the same order.
:func:`compiled_batch` runs many parameter sets in parallel (``numba.prange``). numba is imported,
and the kernels compiled (or loaded from its cache), on the first use of a compiled kernel, not
when this module is imported: a command that never simulates never pays for numba.

Step ``k`` (time ``k dt``), in the order of the loop:

1. actuator command ``u[k]``: the PCD output delayed by the vehicle delay (linear interpolation
   for a fractional delay);
2. actuator: first-order lag ``1/(T s + 1)`` over ``[k-1, k]`` with a first-order hold of the
   command, then its output rate is clipped to the rate limit and its output to the position limit
   (when the vehicle delay is shorter than one step the command is held, first-order accurate);
3. vehicle plus integrator (first-order hold of the surface): pitch rate and pitch;
4. error ``target - pitch``; pilot ``Kp g(t) (TL s + 1)/(TI s + 1)``; the pilot's delay; remnant;
5. the compensator (:mod:`pio_inspect.loop`): its own step ``step(cp, cs, x, x_prev, k)`` (the
   function the kernel receives, compiled by numba and called through a function pointer: the
   kernel has no branch per compensator), its floats ``cp`` (``kernel_params``) and its state
   ``cs`` (zero at the start); no compensator is :func:`~pio_inspect.loop.compensator.identity_step`;
6. verdict statistics: the error through a band-pass (second-order sections, the same recursion
   as :func:`scipy.signal.sosfilt`), its sum of squares in two windows and its zero crossings.

Parameters are packed in flat arrays (layouts below) so one signature serves single runs and
batches. The compiled loop has one explicit signature (the step is a first-class function of
the signature above), so it is compiled once for every compensator and cached on disk; numba is
imported on first use (:func:`compiled_loop`, :func:`compiled_batch`, :func:`compiled_step`).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from parsers.record import FloatArray

from ..loop.compensator import STATE_SLOTS, StepFunction

__all__ = [
    "IP_LEN",
    "P_LEN",
    "S_LEN",
    "compiled_batch",
    "compiled_loop",
    "compiled_step",
    "rate_limited_actuator",
    "run_loop",
    "run_loop_python",
]

# Float parameters p[...]
(
    P_DT,
    P_KP,
    P_LL_R,
    P_LL_PHI,
    P_LL_G0,
    P_LL_G1,
    P_TAU_FRAC,
    P_VD_FRAC,
    P_ACT_PHI,
    P_ACT_G0,
    P_ACT_G1,
    P_RATE,
    P_POS,
    P_DQ,
) = range(14)
P_LEN = 14
# Integer parameters ip[...]
IP_TAU_N, IP_VD_N, IP_NX = range(3)
IP_LEN = 3
# Statistics s[...]: sums of squares of the band-passed error in windows A and B, zero crossings
# in B with the first and last crossing index, rate-saturated samples (all, in B), divergence.
S_SSA, S_SSB, S_NCROSS, S_FIRST, S_LAST, S_SAT, S_SATB, S_DIVERGED, S_NDONE = range(9)
S_LEN = 9

#: |error| beyond which a run is declared diverged and stopped. [rad]
DIVERGENCE_RAD = 1.0e3


def run_loop(
    n: Any,
    p: Any,
    ip: Any,
    step: Any,
    cp: Any,
    cs: Any,
    vphi: Any,
    vg0: Any,
    vg1: Any,
    vcq: Any,
    vct: Any,
    target: Any,
    kpfac: Any,
    remnant: Any,
    sos: Any,
    nsec: Any,
    i_a: Any,
    i_b: Any,
    store: Any,
    o_theta: Any,
    o_q: Any,
    o_err: Any,
    o_pilot: Any,
    o_pcd: Any,
    o_cmd: Any,
    o_surf: Any,
    o_rate: Any,
    o_sat: Any,
    pbuf: Any,
    ubuf: Any,
    xv: Any,
    xt: Any,
    zbp: Any,
    stats: Any,
) -> None:
    """One closed-loop run (see the module docstring); writes the outputs in place.

    ``store`` 0 keeps no history, 1 keeps pitch only, 2 keeps every history. ``pbuf`` and
    ``ubuf`` are ring buffers of lengths ``tau_n + 2`` and ``vd_n + 2`` (step ``k`` in slot
    ``k mod length``; slots not yet written hold the zero history before the start); ``xv``, ``xt`` have
    ``nx`` entries, ``zbp`` ``2 nsec``, ``cs`` (the compensator's state) ``STATE_SLOTS``; all start
    at zero. ``step`` is the compensator's step, ``cp`` its floats. Windows for the verdict are
    ``[i_a, i_b)`` and ``[i_b, n)``.
    """
    dt = p[P_DT]
    kp = p[P_KP]
    ll_r = p[P_LL_R]
    ll_phi = p[P_LL_PHI]
    ll_g0 = p[P_LL_G0]
    ll_g1 = p[P_LL_G1]
    tau_f = p[P_TAU_FRAC]
    vd_f = p[P_VD_FRAC]
    a_phi = p[P_ACT_PHI]
    a_g0 = p[P_ACT_G0]
    a_g1 = p[P_ACT_G1]
    rate_max = p[P_RATE]
    pos_max = p[P_POS]
    dq = p[P_DQ]
    tau_n = ip[IP_TAU_N]
    vd_n = ip[IP_VD_N]
    nx = ip[IP_NX]
    lp = tau_n + 2
    lv = vd_n + 2
    inv_dt = 1.0 / dt
    rate_step = rate_max * dt

    y = 0.0  # actuator output (surface)
    u_prev = 0.0  # actuator command at k-1
    s_ll = 0.0  # pilot lead-lag low-pass state
    e_prev = 0.0
    x_prev = 0.0
    ss_a = 0.0
    ss_b = 0.0
    ncross = 0
    first = -1
    last = -1
    nsat = 0
    nsat_b = 0
    bp_prev = 0.0
    diverged = 0
    done = 0
    u = 0.0
    wp = 0  # ring-buffer slot of step k in pbuf and ubuf
    wu = 0
    for k in range(n):
        # 1. actuator command from the delayed PCD output (known at once when vd_n >= 1)
        if vd_n >= 1:
            i0 = wu + 2  # slot of k - vd_n (never written, so zero, while that is < 0)
            if i0 >= lv:
                i0 -= lv
            i1 = wu + 1  # slot of k - vd_n - 1
            if i1 >= lv:
                i1 -= lv
            u = (1.0 - vd_f) * ubuf[i0] + vd_f * ubuf[i1]
            u_end = u
        else:
            u_end = u_prev
        # 2. rate- and position-limited first-order actuator over [k-1, k]
        sat = 0
        rate = 0.0
        if k > 0:
            y_new = a_phi * y + a_g0 * u_prev + a_g1 * u_end
            dy = y_new - y
            if dy > rate_step:
                y_new = y + rate_step
                sat = 1
            elif dy < -rate_step:
                y_new = y - rate_step
                sat = 1
            if y_new > pos_max:
                y_new = pos_max
            elif y_new < -pos_max:
                y_new = -pos_max
            rate = (y_new - y) * inv_dt
            # 3. vehicle and integrator, first-order hold of the surface
            if nx == 3:  # a second-order vehicle, unrolled (same operations, same order)
                x0 = xv[0]
                x1 = xv[1]
                x2 = xv[2]
                xv[0] = vg0[0] * y + vg1[0] * y_new + vphi[0] * x0 + vphi[1] * x1 + vphi[2] * x2
                xv[1] = vg0[1] * y + vg1[1] * y_new + vphi[3] * x0 + vphi[4] * x1 + vphi[5] * x2
                xv[2] = vg0[2] * y + vg1[2] * y_new + vphi[6] * x0 + vphi[7] * x1 + vphi[8] * x2
            else:
                for i in range(nx):
                    acc = vg0[i] * y + vg1[i] * y_new
                    for jj in range(nx):
                        acc += vphi[i * nx + jj] * xv[jj]
                    xt[i] = acc
                for i in range(nx):
                    xv[i] = xt[i]
            y = y_new
        if nx == 3:
            theta = 0.0 + vct[0] * xv[0] + vct[1] * xv[1] + vct[2] * xv[2]
            q = dq * y + vcq[0] * xv[0] + vcq[1] * xv[1] + vcq[2] * xv[2]
        else:
            theta = 0.0
            q = dq * y
            for i in range(nx):
                theta += vct[i] * xv[i]
                q += vcq[i] * xv[i]
        # 4. error, pilot lead-lag with its gain schedule, pilot delay, remnant
        e = target[k] - theta
        if k > 0:
            s_ll = ll_phi * s_ll + ll_g0 * e_prev + ll_g1 * e
        e_prev = e
        pbuf[wp] = kp * kpfac[k] * (ll_r * e + (1.0 - ll_r) * s_ll)
        i0 = wp + 2  # slot of k - tau_n
        if i0 >= lp:
            i0 -= lp
        i1 = wp + 1  # slot of k - tau_n - 1
        if i1 >= lp:
            i1 -= lp
        x = (1.0 - tau_f) * pbuf[i0] + tau_f * pbuf[i1] + remnant[k]
        # 5. the compensator's own step
        c = step(cp, cs, x, x_prev, k)
        x_prev = x
        ubuf[wu] = c
        if vd_n == 0:
            i1 = wu + 1  # slot of k - 1 (lv == 2)
            if i1 >= lv:
                i1 -= lv
            u = (1.0 - vd_f) * c + vd_f * ubuf[i1]
        u_prev = u
        wp += 1
        if wp >= lp:
            wp = 0
        wu += 1
        if wu >= lv:
            wu = 0
        # 6. verdict statistics on the band-passed error (sosfilt's direct form II transposed)
        v = e
        for sec in range(nsec):
            b0 = sos[sec * 6]
            b1 = sos[sec * 6 + 1]
            b2 = sos[sec * 6 + 2]
            a1 = sos[sec * 6 + 4]
            a2 = sos[sec * 6 + 5]
            z0 = zbp[2 * sec]
            z1 = zbp[2 * sec + 1]
            out = b0 * v + z0
            zbp[2 * sec] = b1 * v - a1 * out + z1
            zbp[2 * sec + 1] = b2 * v - a2 * out
            v = out
        if k >= i_b:
            ss_b += v * v
            nsat_b += sat
            if k > i_b and ((v > 0.0 and bp_prev <= 0.0) or (v < 0.0 and bp_prev >= 0.0)):
                ncross += 1
                if first < 0:
                    first = k
                last = k
        elif k >= i_a:
            ss_a += v * v
        bp_prev = v
        nsat += sat
        if store >= 1:
            o_theta[k] = theta
        if store >= 2:
            o_q[k] = q
            o_err[k] = e
            o_pilot[k] = x
            o_pcd[k] = c
            o_cmd[k] = u
            o_surf[k] = y
            o_rate[k] = rate
            o_sat[k] = sat
        done = k + 1
        if not (abs(e) < DIVERGENCE_RAD):  # also catches NaN
            diverged = 1
            break
    stats[S_SSA] = ss_a
    stats[S_SSB] = ss_b
    stats[S_NCROSS] = ncross
    stats[S_FIRST] = first
    stats[S_LAST] = last
    stats[S_SAT] = nsat
    stats[S_SATB] = nsat_b
    stats[S_DIVERGED] = diverged
    stats[S_NDONE] = done


def _run_batch(
    n: Any,
    p: Any,
    ip: Any,
    step: Any,
    cp: Any,
    vphi: Any,
    vg0: Any,
    vg1: Any,
    vcq: Any,
    vct: Any,
    targets: Any,
    target_index: Any,
    kpfac: Any,
    remnant: Any,
    sos: Any,
    nsec: Any,
    i_a: Any,
    i_b: Any,
    store_pitch: Any,
    o_theta: Any,
    stats: Any,
) -> None:  # pragma: no cover - compiled
    """Many runs in parallel: row ``r`` of ``p``, ``ip``, ``cp``, ``vphi`` ... is one parameter set,
    every run with the same compensator step.

    ``targets[target_index[r]]`` is run ``r``'s target and ``sos[target_index[r]]`` its verdict
    filter (``nsec`` sections, padded with identity sections); ``o_theta`` is ``(runs, n)`` when
    ``store_pitch`` else ``(runs, 1)``; ``stats`` is ``(runs, S_LEN)``.
    """
    runs = p.shape[0]
    dummy = np.zeros(1)
    store = 1 if store_pitch else 0
    for r in prange(runs):
        nx = ip[r, IP_NX]
        pbuf = np.zeros(ip[r, IP_TAU_N] + 2)
        ubuf = np.zeros(ip[r, IP_VD_N] + 2)
        xv = np.zeros(nx)
        xt = np.zeros(nx)
        zbp = np.zeros(2 * nsec)
        cs = np.zeros(STATE_SLOTS)
        st = np.zeros(S_LEN)
        _loop_compiled(
            n,
            p[r],
            ip[r],
            step,
            cp[r],
            cs,
            vphi[r],
            vg0[r],
            vg1[r],
            vcq[r],
            vct[r],
            targets[target_index[r]],
            kpfac,
            remnant,
            sos[target_index[r]],
            nsec,
            i_a,
            i_b,
            store,
            o_theta[r],
            dummy,
            dummy,
            dummy,
            dummy,
            dummy,
            dummy,
            dummy,
            dummy,
            pbuf,
            ubuf,
            xv,
            xt,
            zbp,
            st,
        )
        for i in range(S_LEN):
            stats[r, i] = st[i]


#: Set by :func:`compiled_loop` and :func:`compiled_batch`; the compiled batch reads them as globals.
_loop_compiled: Any = None
prange: Any = range


def _signatures() -> tuple[Any, Any, Any]:
    """numba signatures of the step, the loop and the batch."""
    from numba import types

    a1 = types.float64[::1]
    a2 = types.float64[:, ::1]
    i1 = types.int64[::1]
    i2 = types.int64[:, ::1]
    i64 = types.int64
    step = types.float64(a1, a1, types.float64, types.float64, types.int64)
    fn = types.FunctionType(step)
    loop = types.void(
        i64, a1, i1, fn, a1, a1, a1, a1, a1, a1, a1, a1, a1, a1, a1,
        i64, i64, i64, i64, *([a1] * 9), a1, a1, a1, a1, a1, a1,
    )  # fmt: skip
    batch = types.void(
        i64, a2, i2, fn, a2, a2, a2, a2, a2, a2, a2, i1, a1, a1, a2,
        i64, i64, i64, types.boolean, a2, a2,
    )  # fmt: skip
    return step, loop, batch


@functools.cache
def compiled_loop() -> Any:
    """The compiled :func:`run_loop` (numba, cached on disk next to this module)."""
    global _loop_compiled
    import numba

    _loop_compiled = numba.njit(_signatures()[1], cache=True, nogil=True)(run_loop)
    return _loop_compiled


@functools.cache
def compiled_batch() -> Any:
    """The compiled parallel batch (:func:`_run_batch`, ``numba.prange`` over the runs)."""
    global prange
    import numba

    compiled_loop()
    prange = numba.prange
    return numba.njit(_signatures()[2], cache=True, parallel=True)(_run_batch)


@functools.cache
def compiled_step(step: StepFunction) -> Any:
    """A compensator's step compiled for the loop (numba, cached on disk next to its module)."""
    import numba

    return numba.njit(_signatures()[0], cache=True)(step)


def __getattr__(name: str) -> Any:
    # the compiled loop under its former name, compiled on first use
    if name == "run_loop_numba":
        return compiled_loop()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run_loop_python(
    n: int,
    p: FloatArray,
    ip: np.ndarray[Any, np.dtype[np.int64]],
    vphi: FloatArray,
    vg0: FloatArray,
    vg1: FloatArray,
    vcq: FloatArray,
    vct: FloatArray,
    target: FloatArray,
    kpfac: FloatArray,
    remnant: FloatArray,
    sos: FloatArray,
    nsec: int,
    i_a: int,
    i_b: int,
    *,
    step: StepFunction,
    cp: FloatArray,
) -> tuple[dict[str, FloatArray], FloatArray]:
    """The reference: :func:`run_loop` as plain Python on lists of floats (no numba, no numpy),
    with the compensator's plain step ``step`` and its floats ``cp``.

    Returns the histories (pitch, q, error, pilot, pcd, cmd, surface, rate, saturated) as arrays
    and the statistics.
    """
    names = ("theta", "q", "err", "pilot", "pcd", "cmd", "surf", "rate", "sat")
    outs: dict[str, list[float]] = {k: [0.0] * n for k in names}
    stats = [0.0] * S_LEN
    nx = int(ip[IP_NX])
    run_loop(
        n,
        [float(v) for v in p],
        [int(v) for v in ip],
        step,
        [float(v) for v in cp],
        [0.0] * STATE_SLOTS,
        vphi.tolist(),
        vg0.tolist(),
        vg1.tolist(),
        vcq.tolist(),
        vct.tolist(),
        target.tolist(),
        kpfac.tolist(),
        remnant.tolist(),
        sos.tolist(),
        nsec,
        i_a,
        i_b,
        2,
        outs["theta"],
        outs["q"],
        outs["err"],
        outs["pilot"],
        outs["pcd"],
        outs["cmd"],
        outs["surf"],
        outs["rate"],
        outs["sat"],
        [0.0] * (int(ip[IP_TAU_N]) + 2),
        [0.0] * (int(ip[IP_VD_N]) + 2),
        [0.0] * nx,
        [0.0] * nx,
        [0.0] * (2 * nsec),
        stats,
    )
    return {k: np.asarray(v, dtype=float) for k, v in outs.items()}, np.asarray(stats, dtype=float)


def _rate_limited_actuator(
    u: Any, dt: float, a_phi: float, a_g0: float, a_g1: float, rate_max: float, pos_max: float
) -> Any:
    n = u.shape[0]
    y_out = np.zeros(n)
    y = 0.0
    rate_step = rate_max * dt
    for k in range(1, n):
        y_new = a_phi * y + a_g0 * u[k - 1] + a_g1 * u[k]
        step = y_new - y
        if step > rate_step:
            y_new = y + rate_step
        elif step < -rate_step:
            y_new = y - rate_step
        if y_new > pos_max:
            y_new = pos_max
        elif y_new < -pos_max:
            y_new = -pos_max
        y = y_new
        y_out[k] = y
    return y_out


@functools.cache
def _rate_limited_actuator_numba() -> Any:
    import numba

    return numba.njit(cache=True)(_rate_limited_actuator)


def rate_limited_actuator(
    command_rad: FloatArray,
    dt_s: float,
    time_constant_s: float,
    rate_limit_rad_s: float | None = None,
    position_limit_rad: float | None = None,
) -> FloatArray:
    """The loop's actuator alone: ``1/(T s + 1)``, output rate and position limited.

    The same update as step 2 of :func:`run_loop` (first-order hold of the command, the rate
    clipped over each step), starting at rest at zero.

    Parameters
    ----------
    command_rad
        Actuator command on a uniform grid. [rad]
    dt_s
        Grid step. [s]
    time_constant_s
        T. [s]
    rate_limit_rad_s, position_limit_rad
        Limits, or None for none. [rad/s], [rad]

    Returns
    -------
    FloatArray
        Actuator output (surface). [rad]
    """
    from .discrete import low_pass

    phi, g0, g1 = low_pass(time_constant_s, dt_s)
    rate = np.inf if rate_limit_rad_s is None else rate_limit_rad_s
    pos = np.inf if position_limit_rad is None else position_limit_rad
    u = np.ascontiguousarray(command_rad, dtype=float)
    out: FloatArray = _rate_limited_actuator_numba()(u, dt_s, phi, g0, g1, rate, pos)
    return out
