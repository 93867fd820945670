//! The multirotor's vector field, written once over [`Real`]: for one vehicle (`f64`, what
//! [`Multirotor::derivative`] and [`Multirotor::loads_and_rates`] evaluate) and for a batch of
//! four vehicles in vector lanes (`super::batch`, what campaigns fly).
//!
//! The equations are the module's (`super`): rotor thrust and torque from the rotor speeds,
//! rotor drag `H_i = −ω_i K_r (v_r + w × r_i)`, body drag, Newton and Euler. Every operation is
//! written in the order nalgebra performs it in the vector forms ([`lanes::rotation`],
//! [`lanes::mat_vec`], ...), so the scalar evaluation is bit for bit the one the plant had
//! before the field was written for lanes, and lane `l` of a batch is bit for bit vehicle `l`
//! alone (`super::batch`'s tests hold both).

#[cfg(doc)]
use super::Multirotor;
use super::{MultirotorState, MultirotorTangent};
use hitch_core::MAX_ROTORS;
use hitch_core::lanes::{self, Real, V3};

/// What the vector field reads of one vehicle (`S = f64`) or of a batch's lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct FieldParams<S> {
    pub inv_mass: S,
    pub k_thrust: S,
    pub inv_k_thrust: S,
    pub rotor_speed_min: S,
    pub rotor_speed_max: S,
    /// `1/τ_m`, zero without motor lag.
    pub inv_motor_tau: S,
    /// `K_r` (diagonal).
    pub rotor_drag: V3<S>,
    pub drag_linear: V3<S>,
    pub drag_quadratic: V3<S>,
    /// `J` and `J⁻¹`, row-major.
    pub inertia: [V3<S>; 3],
    pub inertia_inv: [V3<S>; 3],
    /// Rotor positions `r_i` (body frame, m); zero beyond the rotor count.
    pub r: [V3<S>; MAX_ROTORS],
    /// Torque of a unit thrust on rotor `i`: `(y_i, −x_i, σ_i κ)` (the allocation matrix's rows
    /// 1–3).
    pub torque: [V3<S>; MAX_ROTORS],
}

/// Which terms the vector field has; a batch's lanes share it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct FieldShape {
    pub rotors: usize,
    /// First-order motor lag (`τ_m > 0`): thrust from the rotor speeds, which lag the command.
    pub lag: bool,
    pub body_drag: bool,
    pub rotor_drag: bool,
}

/// The state the vector field reads: attitude `[i, j, k, w]`, velocity, body rates, rotor
/// speeds.
pub(super) struct FieldState<'a, S, const N: usize> {
    pub q: [S; 4],
    pub v_w: V3<S>,
    pub w_b: V3<S>,
    pub rotor_speeds: &'a [S; N],
}

/// The exogenous inputs: rotor thrust commands, wind, the external force (world) and torque
/// (body), gravity.
pub(super) struct FieldInputs<'a, S, const N: usize> {
    pub cmd: &'a [S; N],
    pub wind_w: V3<S>,
    pub f_ext: V3<S>,
    pub tau_ext: V3<S>,
}

/// The rotor speed a thrust command asks for, saturated: `√(f / k_f)` clamped to
/// `[ω_min, ω_max]`, the minimum for a command that is not positive (or NaN).
#[inline(always)]
pub(super) fn commanded_speed<S: Real>(p: &FieldParams<S>, f: S) -> S {
    let zero = S::splat(0.0);
    S::select_positive(f, (f * p.inv_k_thrust).sqrt(), zero).max(p.rotor_speed_min).min(p.rotor_speed_max)
}

/// The non-gravitational force (world frame), the torque about the centre of mass (body frame)
/// and the rotor-speed rates of `N` commanded rotors: the module's equations.
#[inline(always)]
pub(super) fn loads<S: Real, const N: usize>(
    p: &FieldParams<S>,
    shape: FieldShape,
    x: &FieldState<'_, S, N>,
    u: &FieldInputs<'_, S, N>,
) -> (V3<S>, V3<S>, [S; N]) {
    let zero = S::splat(0.0);
    let rot = lanes::rotation(&x.q);
    let v_r = if shape.body_drag || shape.rotor_drag {
        let v = [x.v_w[0] - u.wind_w[0], x.v_w[1] - u.wind_w[1], x.v_w[2] - u.wind_w[2]];
        lanes::mat_tr_vec(&rot, &v)
    } else {
        [zero; 3]
    };
    let mut rates = [zero; N];
    let mut f = [zero; N];
    for i in 0..N {
        let c = commanded_speed(p, u.cmd[i]);
        let w_thrust = if shape.lag {
            rates[i] = (c - x.rotor_speeds[i]) * p.inv_motor_tau;
            x.rotor_speeds[i]
        } else {
            c
        };
        f[i] = p.k_thrust * w_thrust * w_thrust;
    }
    let (mut thrust, mut tau) = (zero, [zero; 3]);
    for (fi, a) in f.iter().zip(&p.torque) {
        thrust += *fi;
        for (t, ac) in tau.iter_mut().zip(a) {
            *t += *ac * *fi;
        }
    }
    let (mut df, mut dm) = ([zero; 3], [zero; 3]);
    if shape.rotor_drag {
        // H_i = −ω_i K_r (v_r + w × r_i), Σ H_i and Σ r_i × H_i.
        let (w, k) = (&x.w_b, &p.rotor_drag);
        for i in 0..N {
            let ([rx, ry, rz], wi) = (p.r[i], x.rotor_speeds[i]);
            let hx = -((v_r[0] + (w[1] * rz - w[2] * ry)) * k[0]) * wi;
            let hy = -((v_r[1] + (w[2] * rx - w[0] * rz)) * k[1]) * wi;
            let hz = -((v_r[2] + (w[0] * ry - w[1] * rx)) * k[2]) * wi;
            df = [df[0] + hx, df[1] + hy, df[2] + hz];
            dm = [dm[0] + (ry * hz - rz * hy), dm[1] + (rz * hx - rx * hz), dm[2] + (rx * hy - ry * hx)];
        }
    }
    let mut f_b = [zero + df[0], zero + df[1], thrust + df[2]];
    if shape.body_drag {
        let n = (zero + (v_r[0] * v_r[0] + v_r[1] * v_r[1] + v_r[2] * v_r[2])).sqrt();
        for (c, fc) in f_b.iter_mut().enumerate() {
            *fc += -(p.drag_linear[c] * v_r[c]) - p.drag_quadratic[c] * v_r[c] * n;
        }
    }
    let f_w = lanes::mat_vec(&rot, &f_b);
    let f_w = [f_w[0] + u.f_ext[0], f_w[1] + u.f_ext[1], f_w[2] + u.f_ext[2]];
    let tau = [tau[0] + dm[0] + u.tau_ext[0], tau[1] + dm[1] + u.tau_ext[1], tau[2] + dm[2] + u.tau_ext[2]];
    (f_w, tau, rates)
}

/// Newton and Euler: `v̇ = f/m − g e₃`, `ẇ = J⁻¹(τ − w × J w)`.
#[inline(always)]
pub(super) fn accelerations<S: Real>(
    p: &FieldParams<S>,
    f_w: &V3<S>,
    tau: &V3<S>,
    w_b: &V3<S>,
    g: S,
) -> (V3<S>, V3<S>) {
    let zero = S::splat(0.0);
    let a_w = [f_w[0] * p.inv_mass - zero, f_w[1] * p.inv_mass - zero, f_w[2] * p.inv_mass - g];
    (a_w, angular_acceleration(p, w_b, tau))
}

/// Euler's equation `J ẇ = τ − w × J w`, solved for `ẇ`.
#[inline(always)]
pub(super) fn angular_acceleration<S: Real>(p: &FieldParams<S>, w_b: &V3<S>, tau: &V3<S>) -> V3<S> {
    let c = lanes::cross(w_b, &lanes::mat_vec(&p.inertia, w_b));
    lanes::mat_vec(&p.inertia_inv, &[tau[0] - c[0], tau[1] - c[1], tau[2] - c[2]])
}

/// The tangent `[v, v̇, w, ẇ, ω̇]` of one vehicle.
#[inline(always)]
pub(super) fn tangent(x: &MultirotorState, a_w: &V3<f64>, dw: &V3<f64>, rates: &[f64]) -> MultirotorTangent {
    let b = &x.body;
    let mut d = MultirotorTangent::zeros();
    let head =
        [b.v_w.x, b.v_w.y, b.v_w.z, a_w[0], a_w[1], a_w[2], b.w_b.x, b.w_b.y, b.w_b.z, dw[0], dw[1], dw[2]];
    d.as_mut_slice()[..12].copy_from_slice(&head);
    d.as_mut_slice()[12..12 + rates.len()].copy_from_slice(rates);
    d
}
