"""rotorkernel.ensemble: lanes against the scalar sweep (bit for bit), determinism, refinement, vecmath accuracy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from rotorkernel import DIVERGED, OK, ensemble, static_state, sweep, trajectory
from rotorkernel.ensemble import ERROR_COMPONENTS, forcing_arrays
from rotorkernel.lanes import lane_kernel_damped, padded_width, vector_width
from rotorkernel.model import C_DAMP, N_COEF, coefficients, model_array, power_mode
from rotorkernel.params import ModelParams
from rotorkernel.vecmath import EXP_MIN, KERNEL_FLAGS, signed_power, sincos

S, ZETA0 = 2.0, 0.05
#: Largest allowed distance of the lane sincos from libm, in ulp of libm's value (issue 11).
SINCOS_ULP = 2.0


@njit(cache=True, error_model="numpy")
def _libm_sincos(x, s, c):
    for i in range(x.shape[0]):
        s[i] = math.sin(x[i])
        c[i] = math.cos(x[i])


@njit(**KERNEL_FLAGS)
def _lane_sincos(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


@njit(**KERNEL_FLAGS)
def _lane_power(v, p, out):
    for i in range(v.shape[0]):
        out[i] = signed_power(v[i], p)


def _ulp_error(a, ref):
    return np.max(np.abs(a - ref) / np.spacing(np.abs(ref)))


def _starts(p, m, seed, spread=1e-3):
    """m starting states near the attractor at (S, ZETA0, p), seeded."""
    warm = sweep(static_state(), [S], ZETA0, p, transient_revs=30, record_revs=1,
                 lyapunov=False).final_state[0]
    rng = np.random.default_rng(seed)
    u = warm + spread * rng.standard_normal((m, 10))
    u[:, 8] = np.clip(warm[8] + spread * rng.standard_normal(m), 0.05, 0.95)
    return u


def test_sincos_within_2_ulp_of_libm():
    rng = np.random.default_rng(11)
    near = np.arange(-63662, 63662) * (math.pi / 2)  # multiples of pi/2 up to 1e5 rad
    x = np.concatenate([rng.uniform(-1e5, 1e5, 400_000), rng.uniform(-10, 10, 100_000),
                        near, np.nextafter(near, np.inf), [0.0, 1e-300, -1e-8, 1e5, -1e5]])
    s, c, rs, rc = (np.empty_like(x) for _ in range(4))
    _lane_sincos(x, s, c)
    _libm_sincos(x, rs, rc)
    assert _ulp_error(s, rs) <= SINCOS_ULP
    assert _ulp_error(c, rc) <= SINCOS_ULP


def test_signed_power_matches_pow_to_the_rounding_of_p_log_v():
    rng = np.random.default_rng(12)
    v = np.concatenate([rng.standard_normal(100_000) * 10.0 ** rng.uniform(-12, 2, 100_000),
                        [0.0, -0.0, 1.0, -1.0, 5e-324]])
    for p in (0.3, 1.7, 2.5):
        out = np.empty_like(v)
        _lane_power(v, p, out)
        ref = np.copysign(np.abs(v) ** p, v)
        nz = ref != 0
        assert np.all(out[v == 0.0] == 0.0)
        # what libm's pow underflows to 0 stays at the clamp exp(EXP_MIN), documented
        assert np.all(np.abs(out[~nz & (v != 0.0)]) <= math.exp(EXP_MIN) * (1 + 1e-15))
        # exp(p ln|v|): the rounding of y = p ln|v| costs |y| ulp, so the bound grows with |y|
        bound = (1.0 + np.abs(p * np.log(np.abs(v[nz])))) * 2.0 ** -52
        assert np.all(np.abs(out[nz] - ref[nz]) / np.abs(ref[nz]) <= bound)


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0, 3.0, 1.7])
def test_lanes_equal_sweep_bit_for_bit(p):
    u0s = _starts(p, 5, seed=int(p * 10))
    u0s[2, 9] += 2000.0  # a large attitude angle exercises the range reduction
    res = ensemble(u0s, S, ZETA0, p, transient_revs=1, record_revs=1, lyapunov=False,
                   max_steps_per_rev=600)
    assert np.all(res.status == OK)
    for i, u0 in enumerate(u0s):
        ref = sweep(u0, [S], ZETA0, p, transient_revs=1, record_revs=1, lyapunov=False)
        # one arithmetic (model.rk4_terms) in both shapes: the same bits, not just close
        np.testing.assert_array_equal(res.final_state[i], ref.final_state[0])
        np.testing.assert_array_equal(res.section[i, 0], ref.section[0, 0])


def _diverging_start(u):
    bad = u.copy()
    bad[3] = 1e8  # a housing velocity the explicit step cannot damp stably: the state blows up
    return bad


@pytest.mark.parametrize("p", [3.0, 1.7])
def test_lane_results_do_not_depend_on_batch(p):
    u0s = _starts(p, 13, seed=7)
    u0s[4] = _diverging_start(u0s[4])
    kw = dict(transient_revs=4, record_revs=6, lyapunov=True, max_steps_per_rev=600)
    full = ensemble(u0s, S, ZETA0, p, **kw)
    assert full.status[4] == DIVERGED and np.all(np.isnan(full.section[4]))
    assert np.isnan(full.lyapunov[4]) and np.all(np.isnan(full.final_state[4]))
    assert np.all(np.delete(full.status, 4) == OK)
    rng = np.random.default_rng(3)
    batches = [rng.permutation(13), [0], [12, 4, 5], rng.choice(13, size=17), np.arange(9)]
    for idx in batches:
        part = ensemble(u0s[idx], S, ZETA0, p, **kw)
        for field in ("section", "final_state", "status", "lyapunov", "steps_per_rev", "error"):
            np.testing.assert_array_equal(getattr(part, field), getattr(full, field)[idx], err_msg=field)


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0, 3.0, 1.7])
def test_padding_width_is_whole_registers_and_changes_no_bit(p):
    """A batch is padded to whole registers of this machine (one lane alone: not at all); a lane's
    bits are the same alone and padded to 4, 8 or 16 lanes, so a result does not depend on the
    padding width (AVX2 pads to 4, AVX-512 to 8)."""
    w = vector_width()
    assert padded_width(1) == 1
    for k in (2, 3, w, w + 1, 21):
        assert padded_width(k) % w == 0 and k <= padded_width(k) < k + w
    u0s = _starts(p, 3, seed=11)
    coef = np.empty(N_COEF)
    coefficients(model_array(ModelParams()), S, ZETA0, p, coef)
    fc, fs = forcing_arrays(ModelParams().b, 600)
    kernel = lane_kernel_damped(power_mode(p))
    ends = []
    for width in (1, 3, 4, 8, 16):
        u = np.empty((10, width))
        u[:, :min(width, 3)] = u0s[:width].T
        u[:, min(width, 3):] = u0s[:1].T
        kernel(u, np.ones(width, dtype=np.bool_), 3, 600, fc, fs, coef, np.full(width, coef[C_DAMP]), p)
        ends.append(u[:, :min(width, 3)].copy())
    for got in ends[1:]:
        np.testing.assert_array_equal(got[:, :1], ends[0])
        if got.shape[1] == 3:
            np.testing.assert_array_equal(got, ends[1])


def test_lyapunov_and_record_equal_sweep_bit_for_bit():
    u0 = _starts(3.0, 1, seed=5)
    res = ensemble(u0, S, ZETA0, 3.0, transient_revs=40, record_revs=20, max_steps_per_rev=600)
    ref = sweep(u0[0], [S], ZETA0, 3.0, transient_revs=40, record_revs=20)
    assert res.lyapunov[0] == ref.lyapunov[0]
    np.testing.assert_array_equal(res.section[0], ref.section[0])
    assert res.error[0] == ref.error_estimate[0]


def test_error_estimate_is_one_revolution_at_n_against_2n():
    u0s = _starts(3.0, 3, seed=9)
    res = ensemble(u0s, S, ZETA0, 3.0, transient_revs=3, record_revs=2, lyapunov=False,
                   max_steps_per_rev=600)
    for i in range(3):
        a = trajectory(res.final_state[i], S, ZETA0, 3.0, steps_per_rev=600, revs=1).states[-1]
        b = trajectory(res.final_state[i], S, ZETA0, 3.0, steps_per_rev=1200, revs=1).states[-1]
        expect = np.max(np.abs(a - b)[ERROR_COMPONENTS])
        assert expect > 0 and res.error[i] == pytest.approx(expect, rel=1e-3)


def test_refinement_keeps_first_passing_level_or_flags_the_last():
    u0s = _starts(3.0, 2, seed=13)
    kw = dict(transient_revs=3, record_revs=2, lyapunov=False)
    coarse = ensemble(u0s, S, ZETA0, 3.0, max_steps_per_rev=600, **kw)
    assert np.all(coarse.error > 1e-11)  # the 600-step estimate; 1200 steps shrink it ~16x
    tol = 0.5 * coarse.error.min()
    refined = ensemble(u0s, S, ZETA0, 3.0, max_steps_per_rev=1200, tolerance=tol, **kw)
    direct = ensemble(u0s, S, ZETA0, 3.0, steps_per_rev=1200, max_steps_per_rev=1200, **kw)
    assert np.all(refined.steps_per_rev == 1200) and np.all(refined.converged)
    np.testing.assert_array_equal(refined.section, direct.section)
    np.testing.assert_array_equal(refined.error, direct.error)
    stuck = ensemble(u0s, S, ZETA0, 3.0, max_steps_per_rev=1200, tolerance=1e-16, **kw)
    assert np.all(stuck.steps_per_rev == 1200) and not np.any(stuck.converged)
    assert np.all(stuck.status == OK)
    np.testing.assert_array_equal(stuck.error, direct.error)
    loose = ensemble(u0s, S, ZETA0, 3.0, max_steps_per_rev=1200, tolerance=1.0, **kw)
    assert np.all(loose.steps_per_rev == 600) and np.all(loose.converged)
    np.testing.assert_array_equal(loose.section, coarse.section)


def _eps_at_wall():
    u = np.tile(static_state(), (2, 1))
    u[1, 8] = 1.0
    return u


@pytest.mark.parametrize("kwargs, match", [
    (dict(u0s=np.zeros((3, 9))), "u0s has shape"),
    (dict(u0s=_eps_at_wall()), r"u0s\[1\] eps = 1.0"),
    (dict(max_steps_per_rev=300), "max_steps_per_rev = 300"),
    (dict(tolerance=0.0), "tolerance = 0.0"),
    (dict(s=-1.0), "s = -1.0"),
])
def test_bad_input_is_refused_with_the_field_named(kwargs, match):
    args = dict(u0s=np.tile(static_state(), (2, 1)), s=S, zeta0=ZETA0, p=3.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        ensemble(args.pop("u0s"), args.pop("s"), args.pop("zeta0"), args.pop("p"), **args)
