"""The RISE + adaptive model-reference tracking law, Eqs. (10)-(13) and (37)-(38), at a fixed rate.

Vector slots: outputs `y`, `e` in C's order (for the paper, `[q, v, p, r]`); the input `u` in the
paper's input units (`[elevator_deg, thrust_n, aileron_deg, rudder_deg]`): to the law it is just a vector.

At tick k (t = k dt_s), with left-rectangle (causal) sums for the integrals:

    e_k   = y_k - C x_m,k
    u_k   = -D K_k [e_k - e_0 + Lambda sum_{j<k} e_j dt] - D Pi_k - D sum_{j<k} Y_j phi_hat_j dt   (Eq. 10)
    Pi_{k+1} = Pi_k + beta_k Sgn(e_k) dt                                                       (Eq. 11)
    phi_hat_k = Proj(Gamma N (Y_k^T e_k - sum_{1<=j<=k} (Y_j - Y_{j-1})^T e_j
                             + sum_{j<k} Y_j^T Lambda e_j dt))                                  (Eq. 13)

The sum of (Y_j - Y_{j-1})^T e_j is the exact discrete form of int dY^T/dt e. Y_k's U-columns use
phi_hat_{k-1} (Eq. 9 would otherwise be an algebraic loop through phi_hat_k); see `controller.regressor`.
With `gains.self_tune`, K_k and beta_k follow Eqs. (37)-(38) with the same left-rectangle sums:
beta_i = beta_ci + |e_i| - |e_i(0)| + Lambda_i sum |e_i| dt, K_i = k_ci + e_i^2/2 - e_i(0)^2/2 +
Lambda_i sum e_i^2 dt, and K_k multiplies the bracket of Eq. (10) directly. The robust-only variant
(`adaptive=False`, Table 3 first row) has phi_hat = 0 and skips the regressor.

Reference input: u_m and du_m/dt at t_{k+1} are the reference model's own `u_m(t)`, `u_m_rate(t)`
unless the caller (an outer loop that generates u_m) passes them to `step`; the state carries u_m,k and
du_m,k, so the propagation of x_m over the tick stays exact for the Hermite cubic through both ends.

Anti-windup (`anti_windup=True`, off by default: the paper's law exactly), by conditional integration.
D is diagonal, so input i is driven only by output i. When the unclipped u_k,i lies beyond
[u_min,i, u_max,i], the tick's increments of channel i's integrals (e_int_i, Pi_i, y_phi_int_i) are
skipped if their combined effect on u_i, -d_i (K_i Lambda_i e_i + beta_i sgn(e_i) + (Y_k phi_hat_k)_i) dt,
points further out of the range. Everything else (phi_hat's sums, the self-tuning sums) integrates as usual.

The controller knows only what the paper lets it know: C, the signs D, the reference model and the gains
(and, for anti-windup, the actuator limits).

Rate: the proportional part is a discrete loop e_k+1 ~ (I - dt CB D K) e_k, which diverges once
dt K max|eig(CB D)| exceeds 2 and tracks well only well below 1 (about 0.5); with the paper's K = 300
that asks dt_s <= 1 / (600 max|eig(CB D)|).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controller.projection import project_ball
from controller.reference import ReferenceModel, ReferencePropagator, signal_rms
from controller.regressor import Regressor

GAMMA_SIGNAL_FLOOR = 1e-2
"""Signals whose RMS is below this fraction of the largest are normalised as if they had it."""

PAPER_PHI_BOUND = 1.0e3
"""Projection radius for the paper's gains: a choice (the paper gives none), about 3.5 times the true
||phi|| ~ 290 of the JSBSim stand-in's linearisation at trim (Theta = M C [A - A_m, -B_m])."""


def _is_positive_number(value) -> bool:
    return (isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
            and value > 0.0)


def _positive_vector(name: str, value) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D vector, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f"{name} entries must be finite and > 0, got {arr}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class RiseGains:
    """Gains of Eqs. (10)-(13): diagonal K, beta, Lambda as vectors (one entry per output), scalar Gamma.

    The adaptation gain matrix is `Gamma` times the controller's fixed diagonal normalisation N
    (`gamma_normalisation`); `phi_bound` is the projection
    radius (||phi_hat|| <= phi_bound). With `self_tune`, K and beta are the constants k_c, beta_c of
    Eqs. (37)-(38).
    """

    K: np.ndarray
    beta: np.ndarray
    Lambda: np.ndarray
    Gamma: float
    phi_bound: float
    self_tune: bool = False

    def __post_init__(self) -> None:
        for name in ("K", "beta", "Lambda"):
            object.__setattr__(self, name, _positive_vector(name, getattr(self, name)))
        if not (self.K.shape == self.beta.shape == self.Lambda.shape):
            raise ValueError(f"K, beta, Lambda must have one length, got {self.K.size}, "
                             f"{self.beta.size}, {self.Lambda.size}")
        for name in ("Gamma", "phi_bound"):
            value = getattr(self, name)
            if not _is_positive_number(value):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not isinstance(self.self_tune, bool):
            raise ValueError(f"self_tune must be a bool, got {self.self_tune!r}")

    @classmethod
    def paper(cls) -> RiseGains:
        """Eq. (44): beta = diag(72.4, 81, 79.6, 80.8), K = diag(300, 300.03, 300, 300.1), Lambda = 2 I,
        Gamma = 2 (the paper's 2 I was in its 300-parameter space; here it is 2 N in our 54)."""
        return cls(K=(300.0, 300.03, 300.0, 300.1), beta=(72.4, 81.0, 79.6, 80.8),
                   Lambda=(2.0, 2.0, 2.0, 2.0), Gamma=2.0, phi_bound=PAPER_PHI_BOUND)


@dataclass(frozen=True, eq=False, slots=True)
class RiseState:
    """Everything the law remembers, at the start of tick `k`. Sums are over ticks j < k unless noted.

    - `x_m` (n): reference state at tick k; `y_m` (m): C x_m (kept to save a product per tick);
      `u_m`, `u_m_rate` (m): u_m(t_k) and du_m/dt(t_k).
    - `e0` (m): e(0). `e_int` (m): sum e_j dt. `Pi` (m): the filter of Eq. (11).
    - `y_phi_int` (m): sum Y_j phi_hat_j dt. `Y_prev` (m x p): Y_{k-1} (None before the first tick).
    - `y_rate_e_sum` (p): sum_{1<=j<k} (Y_j - Y_{j-1})^T e_j. `y_lambda_e_int` (p): sum Y_j^T Lambda e_j dt.
    - `phi_hat` (p): the latest estimate, phi_hat_{k-1} (zeros before the first tick).
    - `abs_e_int`, `sq_e_int` (m): sum |e_j| dt, sum e_j^2 dt (Eqs. 37-38).
    - `gains`: the gains in use; replace between ticks with `dataclasses.replace(state, gains=...)`.
    - `K`, `beta` (m): the gains in effect at the last tick (self-tuned or constant).
    """

    k: int
    x_m: np.ndarray
    y_m: np.ndarray
    u_m: np.ndarray
    u_m_rate: np.ndarray
    e0: np.ndarray
    e_int: np.ndarray
    Pi: np.ndarray
    y_phi_int: np.ndarray
    Y_prev: np.ndarray | None
    y_rate_e_sum: np.ndarray
    y_lambda_e_int: np.ndarray
    phi_hat: np.ndarray
    abs_e_int: np.ndarray
    sq_e_int: np.ndarray
    gains: RiseGains
    K: np.ndarray
    beta: np.ndarray


class RiseTelemetry(NamedTuple):
    """What the law shows an observer: `K`, `beta` in effect at the last tick (m), `phi_norm` = ||phi_hat||."""

    K: np.ndarray
    beta: np.ndarray
    phi_norm: float


def gamma_normalisation(reference: ReferenceModel, regressor: Regressor) -> np.ndarray:
    """The diagonal N of the adaptation gain matrix Gamma N (p,).

    The paper's Gamma = 2 I lives in its own 300-parameter scaling; ours has Theta-slots whose signals
    w_j differ by four orders of magnitude in RMS (d beta_m/dt ~ 8, d theta_m/dt ~ 1e-3), so one scalar
    would adapt some parameters 1e7 times faster than others. Each Theta-slot of signal w_j is therefore
    scaled by 1 / max(rms(w_j), GAMMA_SIGNAL_FLOOR * max rms)^2, with the RMS taken along the reference
    trajectory (`signal_rms`): known to the controller, no plant knowledge. The U-slots keep 1, and so
    does everything when the reference trajectory is identically zero.
    """
    rms = signal_rms(reference)
    floor = GAMMA_SIGNAL_FLOOR * rms.max()
    theta_scale = 1.0 / np.maximum(rms, floor) ** 2 if floor > 0 else np.ones_like(rms)
    scale = np.concatenate((np.tile(theta_scale, regressor.m), np.ones(regressor.p - regressor.n_theta)))
    scale.flags.writeable = False
    return scale


def _limits(m: int, u_min, u_max) -> tuple[np.ndarray, np.ndarray]:
    """u_min, u_max as (m,) float vectors (None: unbounded), with u_min < u_max and no NaN."""
    lo = np.full(m, -np.inf) if u_min is None else np.array(u_min, dtype=float)
    hi = np.full(m, np.inf) if u_max is None else np.array(u_max, dtype=float)
    for name, arr in (("u_min", lo), ("u_max", hi)):
        if arr.shape != (m,) or np.any(np.isnan(arr)):
            raise ValueError(f"{name} must be {m} numbers (no NaN), got {arr}")
    if not np.all(lo < hi):
        raise ValueError(f"u_min must be below u_max in every channel, got {lo} and {hi}")
    lo.flags.writeable = hi.flags.writeable = False
    return lo, hi


def _reference_pair(name: str, value, rate, m: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(u_m, du_m/dt) as (m,) vectors, or None when neither is given; one without the other is an error."""
    if value is None and rate is None:
        return None
    if value is None or rate is None:
        raise ValueError(f"{name} and its rate go together: give both or neither")
    pair = np.array(value, dtype=float), np.array(rate, dtype=float)
    if pair[0].shape != (m,) or pair[1].shape != (m,):
        raise ValueError(f"{name} and its rate must have shape ({m},), got {pair[0].shape} and {pair[1].shape}")
    return pair


class RiseController:
    """The law of Eqs. (10)-(13) at a fixed period `dt_s` (s). Knows C, D (diagonal +-1) and the reference.

    `u_min`, `u_max` (m,): the actuator limits in the input's units (None: unbounded), used only by
    `anti_windup` (module docstring); the controller never clips its output.
    """

    def __init__(self, C: np.ndarray, D: np.ndarray, reference: ReferenceModel, dt_s: float,
                 adaptive: bool = True, u_min: np.ndarray | None = None, u_max: np.ndarray | None = None,
                 anti_windup: bool = False) -> None:
        C = np.array(C, dtype=float)
        D = np.array(D, dtype=float)
        m, n = reference.n_outputs, reference.n_states
        if C.shape != (m, n):
            raise ValueError(f"C must be ({m}, {n}) to match the reference model, got {C.shape}")
        if not np.array_equal(C, reference.C):
            raise ValueError("C must be the reference model's C (Eq. 2 uses the same output matrix)")
        if D.shape != (m, m):
            raise ValueError(f"D must be ({m}, {m}), got {D.shape}")
        d = np.diag(D).copy()
        if not np.array_equal(D, np.diag(d)) or not np.all(np.abs(d) == 1.0):
            raise ValueError(f"D must be diagonal with entries +-1, got\n{D}")
        if not _is_positive_number(dt_s):
            raise ValueError(f"dt_s must be a finite number > 0, got {dt_s!r}")
        self.C = C
        self.d = d
        self.reference = reference
        self.dt_s = float(dt_s)
        self.adaptive = bool(adaptive)
        self.u_min, self.u_max = _limits(m, u_min, u_max)
        self.anti_windup = bool(anti_windup)
        self.m, self.n = m, n
        self.regressor = Regressor(d, n)
        self.gamma_scale = gamma_normalisation(reference, self.regressor)
        self._neg_d = -d
        # One matrix-vector product gives [x_m,k+1; w_k; y_m,k+1], w_k = [dx_m/dt; du_m/dt] at tick k,
        # from v = [x_m; u_m,k; du_m,k; u_m,k+1; du_m,k+1].
        prop = ReferencePropagator(reference, self.dt_s).matrix
        signals = np.zeros((n + m, n + 4 * m))
        signals[:n, :n] = reference.A_m
        signals[:n, n:n + m] = reference.B_m
        signals[n:, n + m:n + 2 * m] = np.eye(m)
        self._step_matrix = np.vstack((prop, signals, C @ prop))
        self._w_slice = slice(n, 2 * n + m)
        self._y_m_slice = slice(2 * n + m, 2 * n + 2 * m)
        self._m_shape = (m,)
        self._step_matrix.flags.writeable = False

    def validate_gains(self, gains: RiseGains) -> None:
        """Raise ValueError unless `gains` has one entry per output."""
        if gains.K.shape != (self.m,):
            raise ValueError(f"gains must have {self.m} entries per vector, got {gains.K.size}")

    def initial_state(self, y0: np.ndarray, gains: RiseGains, x_m0: np.ndarray | None = None,
                      u_m0: np.ndarray | None = None, u_m_rate0: np.ndarray | None = None) -> RiseState:
        """State at tick 0 with e(0) = y0 - C x_m0 (x_m0 defaults to zeros). `u_m0`, `u_m_rate0`: u_m and
        du_m/dt at t = 0, both or neither (default: the reference model's own at t = 0)."""
        self.validate_gains(gains)
        y0 = np.array(y0, dtype=float)
        if y0.shape != (self.m,):
            raise ValueError(f"y0 must have shape ({self.m},), got {y0.shape}")
        x_m0 = np.zeros(self.n) if x_m0 is None else np.array(x_m0, dtype=float)
        if x_m0.shape != (self.n,):
            raise ValueError(f"x_m0 must have shape ({self.n},), got {x_m0.shape}")
        given = _reference_pair("u_m0", u_m0, u_m_rate0, self.m)
        u0, du0 = (self.reference.u_m(0.0), self.reference.u_m_rate(0.0)) if given is None else given
        zm, zp = np.zeros(self.m), np.zeros(self.regressor.p)
        return RiseState(
            k=0, x_m=x_m0, y_m=self.C @ x_m0, u_m=u0, u_m_rate=du0,
            e0=y0 - self.C @ x_m0, e_int=zm, Pi=zm, y_phi_int=zm, Y_prev=None, y_rate_e_sum=zp,
            y_lambda_e_int=zp, phi_hat=zp, abs_e_int=zm, sq_e_int=zm, gains=gains,
            K=gains.K, beta=gains.beta)

    def step(self, state: RiseState, y_meas: np.ndarray, u_m_next: np.ndarray | None = None,
             u_m_rate_next: np.ndarray | None = None) -> tuple[np.ndarray, RiseState]:
        """One tick: u_k from y_meas (the measured output at t = k dt_s) and the state at tick k.

        `u_m_next`, `u_m_rate_next`: u_m and its exact du_m/dt at t_{k+1} (the end of this tick), both or
        neither; neither means the reference model's own u_m(t_{k+1}), u_m_rate(t_{k+1})."""
        if y_meas.shape != self._m_shape:
            raise ValueError(f"y_meas must have shape {self._m_shape}, got {y_meas.shape}")
        g = state.gains
        if g.K.shape != self._m_shape:
            self.validate_gains(g)
        dt = self.dt_s
        e = y_meas - state.y_m
        e0 = state.e0
        lam = g.Lambda
        abs_e = np.abs(e)
        sq_e = e * e
        if g.self_tune:
            K = g.K + 0.5 * (sq_e - e0 * e0) + lam * state.sq_e_int
            beta = g.beta + (abs_e - np.abs(e0)) + lam * state.abs_e_int
        else:
            K, beta = g.K, g.beta

        if u_m_next is None and u_m_rate_next is None:
            t_next = (state.k + 1) * dt
            u_next, u_rate_next = self.reference.u_m(t_next), self.reference.u_m_rate(t_next)
        else:
            u_next, u_rate_next = _reference_pair("u_m_next", u_m_next, u_m_rate_next, self.m)
        out = self._step_matrix @ np.concatenate((state.x_m, state.u_m, state.u_m_rate, u_next, u_rate_next))

        u = self._neg_d * (K * (e - e0 + lam * state.e_int) + state.Pi + state.y_phi_int)

        if self.adaptive:
            reg = self.regressor
            w = out[self._w_slice]
            Y = reg.matrix(w, reg.estimate_output(w, state.phi_hat))
            y_t = Y.T
            y_t_e = y_t @ e
            y_rate_e_sum = state.y_rate_e_sum
            if state.Y_prev is not None:
                y_rate_e_sum = y_rate_e_sum + (y_t_e - state.Y_prev.T @ e)
            phi_hat = project_ball(g.Gamma * self.gamma_scale * (y_t_e - y_rate_e_sum + state.y_lambda_e_int),
                                   g.phi_bound)
            y_lambda_e_int = state.y_lambda_e_int + y_t @ (lam * e * dt)
            y_phi = Y @ phi_hat
        else:
            Y, y_rate_e_sum, y_lambda_e_int = None, state.y_rate_e_sum, state.y_lambda_e_int
            phi_hat, y_phi = state.phi_hat, None

        e_int_step, pi_step = e * dt, beta * np.sign(e) * dt
        y_phi_step = None if y_phi is None else y_phi * dt
        if self.anti_windup:
            e_int_step, pi_step, y_phi_step = self._conditional_increments(u, K, lam, e_int_step, pi_step,
                                                                           y_phi_step)
        next_state = RiseState(
            state.k + 1, out[:self.n], out[self._y_m_slice], u_next, u_rate_next, e0,
            state.e_int + e_int_step, state.Pi + pi_step,
            state.y_phi_int if y_phi_step is None else state.y_phi_int + y_phi_step, Y, y_rate_e_sum,
            y_lambda_e_int, phi_hat, state.abs_e_int + abs_e * dt, state.sq_e_int + sq_e * dt, g, K, beta)
        return u, next_state

    def _conditional_increments(self, u, K, lam, e_int_step, pi_step, y_phi_step):
        """The integrals' increments with channel i's zeroed where u_i is beyond its limit and their
        effect on u_i, -d_i (K_i Lambda_i de_int_i + dPi_i + d(y_phi_int)_i), points further out."""
        drive = K * lam * e_int_step + pi_step + (0.0 if y_phi_step is None else y_phi_step)
        effect = self._neg_d * drive
        hold = ((u > self.u_max) & (effect > 0.0)) | ((u < self.u_min) & (effect < 0.0))
        if not hold.any():
            return e_int_step, pi_step, y_phi_step
        return (np.where(hold, 0.0, e_int_step), np.where(hold, 0.0, pi_step),
                None if y_phi_step is None else np.where(hold, 0.0, y_phi_step))

    def reference_output(self, state: RiseState) -> np.ndarray:
        """y_m = C x_m at the state's tick."""
        return state.y_m

    @staticmethod
    def with_gains(state: RiseState, gains: RiseGains) -> RiseState:
        """`state` with `gains` in use from its tick on (a change between two ticks)."""
        return dataclasses.replace(state, gains=gains)

    @staticmethod
    def telemetry(state: RiseState) -> RiseTelemetry:
        """The gains in effect at the last tick and ||phi_hat|| of the latest estimate."""
        return RiseTelemetry(state.K, state.beta, math.sqrt(float(state.phi_hat @ state.phi_hat)))
