"""The cascade step (spec §3): class = compiled kernel = the stages called one by one; start-up rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.control import (
    ADR_SIM,
    VFO_SIM,
    ADRController,
    CascadeController,
    VFOController,
    method_code,
)
from velscale.control import _kernels as K
from velscale.control._records import Reference
from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, get_law
from velscale.scaling import _kernels as SK
from velscale.vehicle import SIM
from velscale.vehicle import _kernels as VK

DT = 0.01
W = math.pi / 25
UNIT = ScalingLimits(1.0, 1.0).kernel  # the paper's box (§4): ν_m = 1, a_m = 1


def _law(method: str, c: np.ndarray, prev: np.ndarray, dt: float, out: np.ndarray) -> tuple:
    """The registry's seam, as the compiled cascade calls it (`apply_law` with the law's code)."""
    return SK.apply_law(get_law(method).code, c, prev, UNIT, dt, out)


def _ref(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paper eq. 24 (spec §7)."""
    s, c = math.sin(W * t), math.cos(W * t)
    s2, c2 = math.sin(2 * W * t), math.cos(2 * W * t)
    return (
        np.array([2 * c, 4 * s, s2]),
        np.array([-2 * W * s, 4 * W * c, 2 * W * c2]),
        np.array([-2 * W * W * c, -4 * W * W * s, -4 * W * W * s2]),
    )


def _closed_loop(ctrl: CascadeController, eta0, T: float, body=SIM, nu0=None, **step_kw):  # type: ignore[no-untyped-def]
    eta = np.array(eta0, dtype=float)
    nu = np.zeros(6) if nu0 is None else np.array(nu0, dtype=float)
    ctrl.reset(0.0, eta)
    args, dist = body.kernel_record(), np.zeros(6)
    out = []
    for k in range(round(T / DT) + 1):
        t = k * DT
        st = ctrl.step(t, eta, *_ref(t), **step_kw)
        out.append((st, eta.copy(), nu.copy()))
        VK.plant_step_rk4(eta, nu, np.array(st.tau), dist, DT, 5, args)
    return out


ETA0 = [-1.0, -1.0, -0.5, 0.0, 0.0, 0.3]


def test_kernel_record_layout_and_live_outputs() -> None:
    ctrl = CascadeController(SIM)
    rec = ctrl.kernel_record()
    assert rec.scaler.code == get_law("I").code
    packed = ScalingLimits(1.0, 1.0).packed  # then the rows of "I-jerk" (zeros for method I)
    np.testing.assert_array_equal(rec.scaler.limits[: packed.shape[0]], packed)
    assert not rec.scaler.limits[packed.shape[0] :].any()
    assert rec.scaler.bumpless is False
    assert rec.t_start == 5.0
    assert rec.dt_nominal == 0.01
    assert rec.out is ctrl.outputs
    o = ctrl.outputs
    assert [f for f in o._fields] == ["nubar_c", "nubar_s", "nu_c", "nu_s", "tau", "nu_hat"]
    arrays = [*o, rec.work, rec.observer.z, rec.observer.eta_v, rec.scaler.memory, rec.vfo.psi_a]
    for a in arrays:
        assert a.dtype == np.float64
        assert a.flags.c_contiguous
        assert a.flags.writeable
    assert rec.observer.z.shape == (3, 6)
    assert rec.work.shape == (8, 6)  # rows 6-7: the attitude kept for the next sample


def test_step_equals_the_compiled_kernel() -> None:
    a = CascadeController(SIM, T_start=1.0)
    b = CascadeController(SIM, T_start=1.0)
    eta, nu = np.array(ETA0), np.zeros(6)
    a.reset(0.0, eta)
    b.reset(0.0, eta)
    args, dist = SIM.kernel_record(), np.zeros(6)
    for k in range(301):
        t = k * DT
        st = a.step(t, eta, *_ref(t))
        r = K.cascade_step(t, eta, Reference(*_ref(t)), b.kernel_record())
        ob = b.outputs
        np.testing.assert_array_equal(st.tau, ob.tau)
        np.testing.assert_array_equal(st.nubar_s, ob.nubar_s)
        np.testing.assert_array_equal(st.nu_hat, ob.nu_hat)
        assert (st.s_v, st.s_a, st.amp_mask, st.rate_mask) == (
            r.s_v,
            r.s_a,
            r.amp_mask,
            r.rate_mask,
        )
        assert (st.dt, st.active, st.theta_a, st.psi_a, st.vfo_flags) == (
            r.dt,
            r.active,
            r.theta_a,
            r.psi_a,
            r.vfo_flags,
        )
        VK.plant_step_rk4(eta, nu, np.array(st.tau), dist, DT, 5, args)


@pytest.mark.parametrize("bumpless", [False, True])
def test_cascade_equals_calling_the_stages(bumpless: bool) -> None:
    """CascadeController.step ≡ ADRController.estimate → VFOController.step → apply_law → ADR.step."""
    T_start = 1.0
    heavy = SIM.replace(B_f=0.8 * SIM.W)  # sinks while dormant, so the bumpless start matters
    ctrl = CascadeController(heavy, method="I", T_start=T_start, bumpless=bumpless)
    vfo = VFOController(VFO_SIM)
    adr = ADRController(heavy, ADR_SIM, dt=DT, T_start=T_start)
    eta, nu = np.array(ETA0), np.zeros(6)
    ctrl.reset(0.0, eta)
    vfo.reset(0.0, eta)
    adr.reset(0.0, eta)
    nu_max = np.ones(4)
    memory = np.zeros(4)
    started = False
    args, dist = heavy.kernel_record(), np.zeros(6)
    for k in range(251):
        t = k * DT
        ref = _ref(t)
        st = ctrl.step(t, eta, *ref)
        # --- the stages by hand
        nu_hat = adr.estimate(t, eta)
        v = vfo.step(t, eta, nu_hat, *ref)
        if t < T_start:
            nubar_s = np.zeros(4)
        else:
            if not started:
                started = True
                memory = np.clip(nu_hat[[0, 3, 4, 5]], -nu_max, nu_max) if bumpless else np.zeros(4)
            nubar_s = np.empty(4)
            dt = t - (k - 1) * DT  # the measured interval (eq. 13)
            _law("I", np.array(v.nubar_c), memory, dt, nubar_s)
            memory = nubar_s
        s = adr.step(t, eta, nubar_s)
        # --- identical, bit for bit: the same kernels in the same order
        np.testing.assert_array_equal(st.nu_hat, nu_hat)
        np.testing.assert_array_equal(st.nu_c, v.nu_c)
        np.testing.assert_array_equal(st.nubar_s, nubar_s)
        np.testing.assert_array_equal(st.nu_s, s.nu_s)
        np.testing.assert_array_equal(st.tau, s.tau)
        assert st.active == s.active == (t >= T_start)
        assert st.theta_a == v.theta_a
        assert st.psi_a == v.psi_a
        VK.plant_step_rk4(eta, nu, np.array(st.tau), dist, DT, 5, args)


def test_custom_scaler_equals_the_built_in_law() -> None:
    calls = []

    def scaler(c: np.ndarray, prev: np.ndarray, dt: float) -> np.ndarray:
        calls.append(dt)
        out = np.empty(4)
        _law("II", c, prev, dt, out)
        return out

    a = _closed_loop(CascadeController(SIM, method="II", T_start=1.0), ETA0, 2.0)
    b = _closed_loop(CascadeController(SIM, method="II", T_start=1.0), ETA0, 2.0, scaler=scaler)
    for (sa, ea, _), (sb, eb, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(ea, eb)
        np.testing.assert_array_equal(sa.tau, sb.tau)
        np.testing.assert_array_equal(sa.nubar_s, sb.nubar_s)
    assert len(calls) == 101
    assert all(d == pytest.approx(DT) for d in calls)


def test_custom_scaler_may_return_a_record_with_nu_s() -> None:
    from velscale.scaling import ScalingLimits, scale_method_one

    lim = ScalingLimits(nu_max=np.ones(4), a_max=np.ones(4))
    a = _closed_loop(CascadeController(SIM, T_start=0.5), ETA0, 1.0)
    b = _closed_loop(
        CascadeController(SIM, T_start=0.5),
        ETA0,
        1.0,
        scaler=lambda c, p, dt: scale_method_one(c, p, lim, dt),
    )
    for (sa, _, _), (sb, _, _) in zip(a, b, strict=True):
        np.testing.assert_allclose(sb.tau, sa.tau, rtol=1e-12, atol=1e-12)
        assert sb.s_a == pytest.approx(sa.s_a)

    def bad(c: np.ndarray, p: np.ndarray, dt: float) -> np.ndarray:
        return np.array([np.nan, 0, 0, 0])

    ctrl = CascadeController(SIM, T_start=0.0)
    ctrl.reset(0.0, np.zeros(6))
    with pytest.raises(ValidationError, match="scaler returned"):
        ctrl.step(0.0, np.zeros(6), *_ref(0.0), scaler=bad)


@pytest.mark.parametrize("method", ["I", "II"])
def test_dormant_phase_then_limits_hold_at_every_sample(method: str) -> None:
    T_start = 1.0
    run = _closed_loop(CascadeController(SIM, method=method, T_start=T_start), ETA0, 3.0)
    for st, _, _ in run:
        if st.t < T_start:
            assert not st.active
            assert not st.tau.any()
            assert not st.nu_s.any()
            assert not st.nubar_s.any()
            assert st.nubar_c.any()  # the VFO runs while dormant
    active = np.array([st.nubar_s for st, _, _ in run if st.active])
    assert np.abs(active).max() <= 1.0 + 1e-12
    # from the zero memory: the first active step is bounded by a_m τ_s as well (spec §3)
    steps = np.diff(np.vstack([np.zeros(4), active]), axis=0)
    assert np.abs(steps).max() <= 1.0 * DT + 1e-12
    assert np.abs(active[0]).max() > 0.0
    # v_s = w_s = 0 always (paper eq. 7-8)
    assert all(st.nu_s[1] == 0.0 and st.nu_s[2] == 0.0 for st, _, _ in run)


def test_saturation_jumps_at_t_start() -> None:
    run = _closed_loop(CascadeController(SIM, method="saturation", T_start=1.0), ETA0, 1.2)
    first = next(st for st, _, _ in run if st.active)
    assert np.abs(first.nubar_s).max() > 10 * DT  # no rate limit


@pytest.mark.parametrize("bumpless", [False, True])
def test_bumpless_start_begins_from_the_clipped_estimate(bumpless: bool) -> None:
    # the vehicle coasts forward and turns while dormant; at T_start the scaling memory is 0, or
    # ν̂[[0, 3, 4, 5]] clipped to D_ν with bumpless=True (spec §3)
    nu0 = [0.8, 0, 0, 0, 0, 2.0]
    ctrl = CascadeController(SIM, T_start=0.3, bumpless=bumpless)
    run = _closed_loop(ctrl, ETA0, 0.4, nu0=nu0)
    k = next(i for i, (st, _, _) in enumerate(run) if st.active)
    st, _, nu = run[k]
    assert st.nu_hat[0] == pytest.approx(nu[0], abs=0.02)  # the ESO has learned the surge
    assert st.nu_hat[0] > 0.4
    assert st.nu_hat[5] > 1.0  # r above ν_max: the memory is clipped
    memory = np.clip(st.nu_hat[[0, 3, 4, 5]], -1, 1) if bumpless else np.zeros(4)
    assert np.abs(st.nubar_s - memory).max() <= DT + 1e-12
    if bumpless:
        assert st.nubar_s[0] > 0.4


def test_reset_restarts_identically() -> None:
    ctrl = CascadeController(SIM, T_start=0.3)
    a = _closed_loop(ctrl, ETA0, 0.6)
    b = _closed_loop(ctrl, ETA0, 0.6)
    for (sa, _, _), (sb, _, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(sa.tau, sb.tau)


def test_inputs_and_options_are_checked() -> None:
    with pytest.raises(ValidationError, match="method"):
        CascadeController(SIM, method="III")
    assert method_code("sat") == get_law("saturation").code
    assert method_code("ii") == get_law("II").code
    with pytest.raises(ValidationError, match=r"a_max\[2\]"):
        CascadeController(SIM, a_max=[1, 1, -0.4, 1])
    with pytest.raises(ValidationError, match="omega_o"):
        CascadeController(SIM, dt=0.1)
    with pytest.raises(ValidationError, match="sigma"):
        CascadeController(SIM, sigma=2)
    ctrl = CascadeController(SIM)
    ctrl.reset(0.0, np.zeros(6))
    ctrl.step(0.0, np.zeros(6), *_ref(0.0))
    with pytest.raises(ValidationError, match="time must increase"):
        ctrl.step(0.0, np.zeros(6), *_ref(0.0))
    with pytest.raises(ValidationError, match=r"eta_meas.*finite"):
        ctrl.step(0.01, [0, 0, np.nan, 0, 0, 0], *_ref(0.0))
    with pytest.raises(ValidationError, match="unstable"):
        ctrl.step(0.5, np.zeros(6), *_ref(0.5))  # a measured interval of 0.49 s
    rec = ctrl.step(0.02, np.zeros(6), *_ref(0.02))
    assert not rec.tau.flags.writeable
    assert rec.dt == pytest.approx(0.02)


def test_qp_scaler_between_the_stages_matches_the_closed_form() -> None:
    pytest.importorskip("daqp")
    from velscale.scaling import ScalingLimits, scale_method_two_qp

    lim = ScalingLimits(nu_max=np.ones(4), a_max=np.ones(4))
    a = _closed_loop(CascadeController(SIM, method="II", T_start=0.2), ETA0, 0.6)
    b = _closed_loop(
        CascadeController(SIM, method="II", T_start=0.2),
        ETA0,
        0.6,
        scaler=lambda c, p, dt: scale_method_two_qp(c, p, lim, dt),
    )
    for (sa, _, _), (sb, _, _) in zip(a, b, strict=True):
        np.testing.assert_allclose(sb.nubar_s, sa.nubar_s, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(sb.tau, sa.tau, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", ["I", "II", "saturation"])
def test_zero_start_first_scaled_command_is_the_law_from_zero(method: str) -> None:
    # bumpless=False (spec §3): at the first active sample the memory is exactly 0, even though the
    # vehicle moves (ν̂ ≠ 0): ν̄_s = apply_law(method, ν̄_c, prev = 0, limits, dt)
    ctrl = CascadeController(SIM, method=method, T_start=0.3, bumpless=False)
    run = _closed_loop(ctrl, ETA0, 0.4, nu0=[0.8, 0, 0, 0, 0, 2.0])
    k = next(i for i, (s, _, _) in enumerate(run) if s.active)
    st = run[k][0]
    assert np.abs(st.nu_hat[[0, 5]]).min() > 0.4  # a bumpless start would differ
    dt = st.t - run[k - 1][0].t  # the measured interval (eq. 13), not exactly DT in floats
    assert st.dt == dt
    want = np.empty(4)
    res = _law(method, np.array(st.nubar_c), np.zeros(4), dt, want)
    np.testing.assert_array_equal(st.nubar_s, want)
    assert (st.s_v, st.s_a, st.amp_mask, st.rate_mask) == res


def test_theta_at_the_guard_is_refused() -> None:
    from velscale.errors import SingularityError

    ctrl = CascadeController(SIM, T_start=0.0)
    bad = [0, 0, 0, 0, math.pi / 2 - 1e-9, 0]
    with pytest.raises(SingularityError, match=r"eta0\[4\]: theta = "):
        ctrl.reset(0.0, bad)
    ctrl.reset(0.0, np.zeros(6))
    with pytest.raises(SingularityError, match=r"eta_meas\[4\]: theta = 1\.57.*THETA_GUARD"):
        ctrl.step(0.0, bad, *_ref(0.0))
    with pytest.raises(ValidationError, match=r"^t = 'x' is not a number"):
        ctrl.step("x", bad, *_ref(0.0))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"^eta_meas must have shape \(6,\), got \(2, 6\)"):
        ctrl.step(0.0, np.zeros((2, 6)), *_ref(0.0))
    rec = ctrl.step(0.0, np.zeros(6), *_ref(0.0))  # nothing was half done
    assert np.isfinite(rec.tau).all()
    assert np.abs(rec.tau).max() < 1e-9  # z = 0 at the first sample


@pytest.mark.parametrize(("method", "bumpless"), [("I", False), ("II", True), ("saturation", True)])
def test_library_composition_equals_the_compiled_step(method: str, bumpless: bool) -> None:
    """`cascade_sample` over VFOController → VelocityScaler → ADRController ≡ the compiled step."""
    from velscale.control import CascadeBlocks, cascade_sample
    from velscale.scaling import ScalingLimits, VelocityScaler

    T_start = 1.0
    heavy = SIM.replace(B_f=0.8 * SIM.W)
    ctrl = CascadeController(heavy, method=method, T_start=T_start, bumpless=bumpless)
    blocks = CascadeBlocks(
        VFOController(VFO_SIM),
        VelocityScaler(ScalingLimits(nu_max=1.0, a_max=1.0), method),
        ADRController(heavy, ADR_SIM, dt=DT, T_start=T_start),
        np.ones(4),
        bumpless,
    )
    eta, nu = np.array(ETA0), np.zeros(6)
    ctrl.reset(0.0, eta)
    blocks.vfo.reset(0.0, eta)
    blocks.adr.reset(0.0, eta)
    args, dist = heavy.kernel_record(), np.zeros(6)
    for k in range(251):
        t = k * DT
        a = ctrl.step(t, eta, *_ref(t))
        b = cascade_sample(t, eta, *_ref(t), blocks)
        for f in ("nubar_c", "nubar_s", "nu_c", "nu_s", "tau", "nu_hat"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
        assert (a.t, a.dt, a.active, a.s_v, a.s_a, a.amp_mask, a.rate_mask) == (
            b.t, b.dt, b.active, b.s_v, b.s_a, b.amp_mask, b.rate_mask
        )  # fmt: skip
        assert (a.theta_a, a.psi_a, a.vfo_flags) == (b.theta_a, b.psi_a, b.vfo_flags)
        VK.plant_step_rk4(eta, nu, np.array(a.tau), dist, DT, 5, args)


def test_compiled_and_composed_samples_can_be_mixed() -> None:
    """Both paths advance the same state: alternating them equals the compiled path alone."""

    def scaler(c: np.ndarray, prev: np.ndarray, dt: float) -> np.ndarray:
        out = np.empty(4)
        _law("I", c, prev, dt, out)
        return out

    a = CascadeController(SIM, T_start=0.5, bumpless=True)
    b = CascadeController(SIM, T_start=0.5, bumpless=True)
    eta, nu = np.array(ETA0), np.zeros(6)
    a.reset(0.0, eta)
    b.reset(0.0, eta)
    args, dist = SIM.kernel_record(), np.zeros(6)
    for k in range(201):
        t = k * DT
        sa = a.step(t, eta, *_ref(t))
        sb = b.step(t, eta, *_ref(t), scaler=scaler if k % 3 else None)
        np.testing.assert_array_equal(sa.tau, sb.tau)
        np.testing.assert_array_equal(sa.nubar_s, sb.nubar_s)
        VK.plant_step_rk4(eta, nu, np.array(sa.tau), dist, DT, 5, args)
