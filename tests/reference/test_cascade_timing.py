"""An independent NumPy oracle of one cascade sample in the order of spec §3, against CascadeController.

The reference below is written from the spec alone (no velscale kernels): the kinematics of §1, the
plant of §2 with RK4, the VFO of §4, method I of §5.2 and the ESO / ADR of §6, run in the spec's order

    ν̂_k → VFO → scaling (method I) → τ_k → plant over [t_k, t_k+1) → ESO update → η_ν update

while `CascadeController` defers the ESO/η_ν update to the next sample (when the interval is known).
Both closed loops run side by side from the same initial state and the same measurement noise and
sample times; they must agree to 1e-10 (round-off only; about 1e-12 is typical).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.control import ADR_SIM, VFO_SIM, CascadeController
from velscale.vehicle import SIM, RigidBody

W_REF = math.pi / 25  # eq. 24
ETA0 = np.array([-1.0, -1.0, -0.5, 0.0, 0.0, 0.3])
NU0 = np.array([0.9, 0.0, 0.0, 0.0, 0.0, 1.5])  # coasting and turning while dormant
T_START = 0.6
N_SAMPLES = 300
DT = 0.01
ATOL = 1e-10


# ----------------------------------------------------------------------------- spec §1
def rot(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = R_z(ψ) R_y(θ) R_x(φ) (eq. 3, ZYX)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    Rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    return Rz @ Ry @ Rx


def tmat(phi: float, theta: float) -> np.ndarray:
    """T(φ, θ) of eq. 4."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def tmat_inv(phi: float, theta: float) -> np.ndarray:
    """T⁻¹ = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]] (spec §1)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def jac(eta: np.ndarray) -> np.ndarray:
    J = np.zeros((6, 6))
    J[:3, :3] = rot(eta[3], eta[4], eta[5])
    J[3:, 3:] = tmat(eta[3], eta[4])
    return J


def jac_inv(eta: np.ndarray) -> np.ndarray:
    Ji = np.zeros((6, 6))
    Ji[:3, :3] = rot(eta[3], eta[4], eta[5]).T
    Ji[3:, 3:] = tmat_inv(eta[3], eta[4])
    return Ji


# ----------------------------------------------------------------------------- spec §2
def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class Plant:
    """M ν̇ + C(ν)ν + D(ν)ν + g(η) = S τ, η̇ = J(η)ν, from the body's parameters (spec §2)."""

    def __init__(self, body: RigidBody) -> None:
        self.M = np.diag([body.m] * 3 + [0.0] * 3)
        self.M[3:, 3:] = body.I_b
        self.M = self.M + body.M_A
        self.Minv = np.linalg.inv(self.M)
        self.S, self.dl, self.dq = body.S_act, body.d_l, body.d_q
        self.W, self.B, self.BG = body.m * body.g, body.B_f, body.BG

    def rhs(self, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        M = self.M
        a1 = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
        a2 = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
        C = np.zeros((6, 6))
        C[:3, 3:] = -skew(a1)
        C[3:, :3] = -skew(a1)
        C[3:, 3:] = -skew(a2)
        D = np.diag(self.dl + self.dq * np.abs(nu))
        sf, cf = math.sin(eta[3]), math.cos(eta[3])
        st, ct = math.sin(eta[4]), math.cos(eta[4])
        wb, bb = self.W - self.B, self.BG * self.B
        g = np.array([wb * st, -wb * ct * sf, -wb * ct * cf, bb * ct * sf, bb * st, 0.0])
        return jac(eta) @ nu, self.Minv @ (self.S @ tau - C @ nu - D @ nu - g)

    def step(self, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray, dt: float, n_sub: int = 5):  # type: ignore[no-untyped-def]
        """Classic RK4, `n_sub` substeps, τ held (spec §9)."""
        h = dt / n_sub
        for _ in range(n_sub):
            k1 = self.rhs(eta, nu, tau)
            k2 = self.rhs(eta + 0.5 * h * k1[0], nu + 0.5 * h * k1[1], tau)
            k3 = self.rhs(eta + 0.5 * h * k2[0], nu + 0.5 * h * k2[1], tau)
            k4 = self.rhs(eta + h * k3[0], nu + h * k3[1], tau)
            eta = eta + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            nu = nu + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return eta, nu


# ----------------------------------------------------------------------------- spec §3-§6
def wrap(a: float) -> float:
    """To (−π, π]."""
    r = math.remainder(a, 2 * math.pi)
    return math.pi if r == -math.pi else r


class Reference:
    """Spec §3 in its own order, with the state of §6 (ẑ, η_ν) advanced at the end of each sample."""

    def __init__(self, body: RigidBody, eta0: np.ndarray, *, bumpless: bool) -> None:
        self.kp, self.ka, self.kphi = VFO_SIM.k_p, VFO_SIM.k_a, VFO_SIM.k_phi
        self.theta_max, self.eps_h = VFO_SIM.theta_max, VFO_SIM.eps_h
        self.wc, self.wo = ADR_SIM.omega_c, ADR_SIM.omega_o
        self.B_hat = np.diag(1.0 / np.diag(Plant(body).M)) @ body.S_act  # M̂ = diag(M)
        self.B_pinv = np.linalg.pinv(self.B_hat)
        self.bumpless = bumpless
        self.z = np.zeros((3, 6))
        self.eta_v = eta0.copy()  # ξ(0) = 0
        self.nu_s_prev = np.zeros(6)
        self.memory = np.zeros(4)
        self.started = False
        self.psi_a, self.theta_a = eta0[5], eta0[4]  # ψ_a on the branch of ψ(0)

    def vfo(self, eta, nu_hat, pd, dpd, ddpd):  # type: ignore[no-untyped-def]
        """Spec §4, σ = +1."""
        R = rot(eta[3], eta[4], eta[5])
        h = self.kp * (pd - eta[:3]) + dpd
        dh = self.kp * (dpd - R @ nu_hat[:3]) + ddpd
        rho = math.hypot(h[0], h[1])
        hn = float(np.linalg.norm(h))
        if hn < self.eps_h:
            psi_a, theta_a, dpsi_a, dtheta_a = self.psi_a, self.theta_a, 0.0, 0.0
        else:
            if rho < 1e-6 + 1e-3 * hn:
                psi_a, dpsi_a = self.psi_a, 0.0
                theta_a, dtheta_a = math.atan2(-h[2], rho), 0.0
            else:
                psi_a = self.psi_a + wrap(math.atan2(h[1], h[0]) - self.psi_a)  # Atan2c
                dpsi_a = (dh[1] * h[0] - h[1] * dh[0]) / rho**2
                drho = (h[0] * dh[0] + h[1] * dh[1]) / rho
                theta_a = math.atan(-h[2] / rho)
                dtheta_a = -(dh[2] * rho - h[2] * drho) / (rho**2 + h[2] ** 2)
            if abs(theta_a) > self.theta_max:
                theta_a, dtheta_a = math.copysign(self.theta_max, theta_a), 0.0
        self.psi_a, self.theta_a = psi_a, theta_a
        u_c = h @ R[:, 0]
        rates = np.array(
            [
                self.kphi * (0.0 - eta[3]),
                self.ka * (theta_a - eta[4]) + dtheta_a,
                self.ka * (psi_a - eta[5]) + dpsi_a,
            ]
        )
        return np.concatenate([[u_c, 0.0, 0.0], tmat_inv(eta[3], eta[4]) @ rates])

    @staticmethod
    def method_one(c: np.ndarray, prev: np.ndarray, dt: float) -> np.ndarray:
        """Spec §5.2 with ν_m = a_m = 1."""
        s_v = 1.0 / max(1.0, float(np.max(np.abs(c))))
        d = s_v * c - prev
        s_a = 1.0 / max(1.0, float(np.max(np.abs(d))) / dt)
        return prev + s_a * d

    def sample(self, t: float, dt_scale: float, eta_m: np.ndarray, ref):  # type: ignore[no-untyped-def]
        """Steps 2, 4 and 5 of spec §3 at t_k; returns (ν̂, ν_c, ν_s, τ)."""
        Ji = jac_inv(eta_m)
        nu_hat = self.nu_s_prev - Ji @ self.z[1]  # step 2 (§6)
        nu_c = self.vfo(eta_m, nu_hat, *ref)  # step 4
        if t < T_START:  # step 5, dormant
            nu_s, tau = np.zeros(6), np.zeros(6)
        else:
            if not self.started:
                self.started = True
                self.memory = np.clip(nu_hat[[0, 3, 4, 5]], -1, 1) if self.bumpless else np.zeros(4)
            nb = self.method_one(nu_c[[0, 3, 4, 5]], self.memory, dt_scale)
            self.memory = nb
            nu_s = np.array([nb[0], 0.0, 0.0, nb[1], nb[2], nb[3]])
            tau = self.B_pinv @ Ji @ (self.wc * self.z[1] + self.z[2])  # §6
        self.eta_m, self.nu_s, self.tau = eta_m, nu_s, tau
        return nu_hat, nu_c, nu_s, tau

    def update(self, dt: float) -> None:
        """Step 7: ESO update to k+1 with the data of sample k, then η_ν (spec §3, §6)."""
        J = jac(self.eta_m)
        xi = self.eta_v - self.eta_m
        b = J @ self.B_hat @ self.tau
        z1, z2, z3 = self.z
        e = xi - z1
        wo = self.wo
        self.z = np.array(
            [z1 + dt * (z2 + 3 * wo * e), z2 + dt * (z3 - b + 3 * wo**2 * e), z3 + dt * wo**3 * e]
        )
        self.eta_v = self.eta_v + dt * (J @ self.nu_s)
        self.nu_s_prev = self.nu_s


def reference_eq24(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s, c = math.sin(W_REF * t), math.cos(W_REF * t)
    s2, c2 = math.sin(2 * W_REF * t), math.cos(2 * W_REF * t)
    w = W_REF
    return (
        np.array([2 * c, 4 * s, s2]),
        np.array([-2 * w * s, 4 * w * c, 2 * w * c2]),
        np.array([-2 * w * w * c, -4 * w * w * s, -4 * w * w * s2]),
    )


HEAVY = SIM.replace(B_f=0.8 * SIM.W)


@pytest.mark.parametrize("bumpless", [False, True], ids=["zero-start", "bumpless"])
@pytest.mark.parametrize("body", [SIM, HEAVY], ids=["SIM", "heavy"])
@pytest.mark.parametrize(
    ("noise", "jitter"), [(0.0, 0.0), (1e-3, 0.0), (0.0, 0.3), (1e-3, 0.3)],
    ids=["clean", "noise", "jitter", "noise+jitter"],
)  # fmt: skip
def test_cascade_step_matches_the_spec_order(
    body: RigidBody, bumpless: bool, noise: float, jitter: float
) -> None:
    rng = np.random.default_rng(2026)
    intervals = DT * (1.0 + jitter * rng.uniform(-1.0, 1.0, N_SAMPLES))
    ts = np.concatenate([[0.0], np.cumsum(intervals)])
    noises = noise * rng.normal(size=(N_SAMPLES + 1, 6))

    ctrl = CascadeController(body, method="I", T_start=T_START, bumpless=bumpless)
    ctrl.reset(0.0, ETA0)
    ref_ctrl = Reference(body, ETA0, bumpless=bumpless)
    ref_plant = Plant(body)
    eta_a, nu_a = ETA0.copy(), NU0.copy()  # loop under test (RigidBody.step_rk4)
    eta_b, nu_b = ETA0.copy(), NU0.copy()  # reference loop (NumPy plant)
    diff = np.empty((N_SAMPLES + 1, 36))  # |controller − reference| per sample
    saw_active = False
    for k, t in enumerate(ts):
        t = float(t)
        ref = reference_eq24(t)
        st = ctrl.step(t, eta_a + noises[k], *ref)
        dt_scale = t - float(ts[k - 1]) if k > 0 else DT
        nu_hat, nu_c, nu_s, tau = ref_ctrl.sample(t, dt_scale, eta_b + noises[k], ref)
        assert st.active == (t >= T_START)
        if st.active and not saw_active:
            # the start really differs: from the clipped ν̂ (far from 0) or from 0 (one a_m τ_s step)
            first_u = abs(st.nubar_s[0])
            assert first_u > 0.2 if bumpless else first_u <= 1.0 * dt_scale + 1e-12
        saw_active |= st.active
        got = np.concatenate([st.nu_hat, st.nu_c, st.nu_s, st.tau, eta_a, nu_a])
        want = np.concatenate([nu_hat, nu_c, nu_s, tau, eta_b, nu_b])
        diff[k] = np.abs(got - want)
        if k < N_SAMPLES:
            h = float(ts[k + 1]) - t
            eta_a, nu_a = body.step_rk4(eta_a, nu_a, st.tau, h)
            eta_b, nu_b = ref_plant.step(eta_b, nu_b, tau, h)
            ref_ctrl.update(h)
    assert saw_active
    assert np.abs(eta_a[:3] - ETA0[:3]).max() > 0.1  # the loop really moved the vehicle
    kw, i = (int(j) for j in np.unravel_index(int(np.argmax(diff)), diff.shape))
    names = ("nu_hat", "nu_c", "nu_s", "tau", "eta", "nu")
    assert diff.max() <= ATOL, (
        f"{names[i // 6]}[{i % 6}] differs by {diff.max():.3g} at sample {kw} (t = {ts[kw]:.4f} s)"
    )
