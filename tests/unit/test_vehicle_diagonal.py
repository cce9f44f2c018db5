"""The diagonal path of the RK4 plant (`PlantModel.diagonal`) against the full products, bit for bit.

`plant_step_rk4` skips the products with the zero entries of a diagonal M, M⁻¹ and S_act
(`velscale.vehicle._kernels.rk4_diagonal`) and hands a step whose new state would be non-finite back
to the full products: the new state must equal the full path's to the last bit (NaN payloads
included), for finite and non-finite inputs and signed zeros alike.
"""

from __future__ import annotations

import numpy as np
import pytest

from velscale.sim import paper_simulation, simulate
from velscale.vehicle import AIRSHIP, SIM, RigidBody, airship
from velscale.vehicle import _kernels as VK


def _bits(*arrays: np.ndarray) -> list[int]:
    return np.concatenate(arrays).view(np.int64).tolist()


def _step(body: RigidBody, diagonal: bool, eta, nu, tau, dist, dt, n_sub):  # type: ignore[no-untyped-def]
    e, n = np.array(eta, dtype=float), np.array(nu, dtype=float)
    rec = body.kernel_record()._replace(diagonal=diagonal)
    try:
        VK.plant_step_rk4(e, n, np.asarray(tau, float), np.asarray(dist, float), dt, n_sub, rec)
    except ZeroDivisionError as exc:  # T(φ, θ) at cθ = 0 exactly
        return repr(exc)
    return _bits(e, n)


def test_presets_are_diagonal_and_a_full_mass_matrix_is_not() -> None:
    for body in (SIM, AIRSHIP, airship(actuate_roll=True)):
        assert body.kernel_record().diagonal
    a = np.random.default_rng(3).normal(size=(6, 6))
    full = SIM.replace(M_A=SIM.M_A + 0.05 * a @ a.T)  # off-diagonal added mass
    assert not full.kernel_record().diagonal
    assert not SIM.replace(S_act=np.eye(6) + np.diag(np.full(5, 0.2), 1)).kernel_record().diagonal
    assert VK.is_diagonal(np.diag([1.0, -0.0, 2.0]) + np.diag([-0.0, 0.0], 1))


@pytest.mark.parametrize("body", [SIM, AIRSHIP, SIM.replace(B_f=0.8 * SIM.W, BG=0.07)])
def test_diagonal_path_equals_the_full_products_bit_for_bit(body: RigidBody) -> None:
    rng = np.random.default_rng(7)
    scales = np.array([0.0, 1e-300, 1e-3, 1.0, 1e3, 1e150, 1e300])
    specials = np.array([np.inf, -np.inf, np.nan, -0.0, 0.0])
    n_nonfinite = 0
    for trial in range(1500):
        vecs = [rng.normal(size=6) * rng.choice(scales) for _ in range(4)]
        vecs[0][4] = np.clip(vecs[0][4], -1.5, 1.5)
        if trial % 3 == 0:  # some non-finite or signed-zero entries
            for v in vecs:
                mask = rng.random(6) < 0.15
                v[mask] = rng.choice(specials, int(mask.sum()))
        eta, nu, tau, dist = vecs
        dt, n_sub = float(rng.choice([0.01, 0.03, 1.0])), int(rng.integers(1, 6))
        full = _step(body, False, eta, nu, tau, dist, dt, n_sub)
        fast = _step(body, True, eta, nu, tau, dist, dt, n_sub)
        assert fast == full, (eta, nu, tau, dist, dt, n_sub)
        n_nonfinite += isinstance(full, list) and not np.all(
            np.isfinite(np.array(full).view(float))
        )
    assert n_nonfinite > 50  # the fallback to the full products was exercised


def test_a_paper_run_is_the_same_with_and_without_the_diagonal_path(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    sc = paper_simulation("II", t_end=12.0)
    fast = simulate(sc)
    kernel_record = RigidBody.kernel_record
    monkeypatch.setattr(
        RigidBody, "kernel_record", lambda self: kernel_record(self)._replace(diagonal=False)
    )
    full = simulate(sc)
    for name in ("eta", "nu", "tau", "nu_hat", "nubar_s"):
        assert _bits(getattr(fast, name).ravel()) == _bits(getattr(full, name).ravel()), name


def test_the_controllers_diagonal_product_equals_the_full_sum_bit_for_bit() -> None:
    # B̂τ and B̂⁺J⁻¹v of the ADR (spec §6) take `matrix_product`'s diagonal branch for every preset
    from velscale.control import ADRController
    from velscale.vehicle._kernels import matrix_product

    adr = ADRController(SIM)
    assert adr._obs.diagonal
    assert adr._law.diagonal
    a = np.random.default_rng(5).normal(size=(6, 6))
    assert ADRController(SIM.replace(M_A=SIM.M_A + 0.05 * a @ a.T))._law.diagonal  # B̂ uses diag(M)
    rng = np.random.default_rng(9)
    specials = np.array([np.inf, -np.inf, np.nan, -0.0, 0.0])
    for A in (adr.B_hat, adr.B_pinv, np.diag([1.0, -0.0, 2.5, 0.0, -3.0, 1e-300])):
        for trial in range(400):
            x = rng.normal(size=6) * rng.choice([0.0, 1e-300, 1.0, 1e300])
            if trial % 2:
                mask = rng.random(6) < 0.2
                x[mask] = rng.choice(specials, int(mask.sum()))
            full, fast = np.empty(6), np.empty(6)
            matrix_product(False, A, x, full)
            matrix_product(True, A, x, fast)
            assert _bits(fast) == _bits(full), (A, x)


def test_the_kept_attitude_is_used_only_for_the_same_nonzero_angles() -> None:
    # the observer's J(η_k) reads the attitude kept at the previous sample (work rows 6-7)
    from velscale.vehicle._kernels import attitude_of_previous, keep_attitude

    work = np.zeros((8, 6))
    eta = np.array([1.0, 2.0, 3.0, 0.3, -0.2, 2.9])
    assert attitude_of_previous(eta, work) == VK.attitude(eta)  # zeros kept: computed
    keep_attitude(eta, VK.attitude(eta), work)
    work[7] += 1.0  # mark the kept values: a hit returns them
    assert attitude_of_previous(eta, work) == tuple(VK.attitude(eta)[i] + 1.0 for i in range(6))
    for i, v in ((3, 0.30000000000000004), (4, 0.0), (5, np.nan)):
        other = eta.copy()
        other[i] = v
        keep_attitude(other, VK.attitude(other), work)
        work[7] += 1.0
        hit = v == v and v != 0.0
        got = attitude_of_previous(other, work)
        assert (got != VK.attitude(other)) == hit or v != v
    signed = np.array([0.0, 0.0, 0.0, -0.0, 0.1, 0.2])
    keep_attitude(np.array([0, 0, 0, 0.0, 0.1, 0.2]), VK.attitude(np.zeros(6)), work)
    assert _bits(np.array(attitude_of_previous(signed, work))) == _bits(
        np.array(VK.attitude(signed))
    )  # −0.0 == 0.0, but sin(−0.0) = −0.0: not taken from the kept rows
