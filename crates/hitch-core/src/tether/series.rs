//! [`ThrustSeries`]: `Φ`'s time derivatives order by order (see its docs).

use super::{LinkTrig, ORDER, PlatformState, TetherModel};
use crate::lanes::{Real, V3, add, cross, mat_vec, scale};

/// `n!` for the orders used here.
const FACT: [f64; ORDER] = [1.0, 1.0, 2.0, 6.0, 24.0];

/// What [`ThrustSeries`] needs of the model, in `f64` or in lanes ([`Real`]).
#[derive(Debug, Clone, Copy)]
pub struct SeriesModel<S> {
    /// `m` (kg).
    pub mass: S,
    /// `J̄_W` (kg).
    pub jbar: S,
    /// `τ̄_W` (N).
    pub taubar: S,
    /// `g` (m/s²).
    pub gravity: S,
}

impl SeriesModel<f64> {
    /// Of `model`.
    pub fn of(model: &TetherModel) -> Self {
        Self { mass: model.mass, jbar: model.jbar(), taubar: model.taubar(), gravity: model.gravity }
    }
}

/// What [`ThrustSeries`] needs of the platform's motion, in `f64` or in lanes.
#[derive(Debug, Clone, Copy)]
pub struct SeriesPlatform<S> {
    /// `R_C` (rows).
    pub r_c: [V3<S>; 3],
    /// `[p_C, ṗ_C, p̈_C, p⃛_C, p⁗_C]` (world).
    pub p: [V3<S>; ORDER],
    /// `[ω_C, ω̇_C, ω̈_C, ω⃛_C]` (in `F_C`).
    pub w: [V3<S>; ORDER - 1],
}

impl SeriesPlatform<f64> {
    /// Of `pf`.
    pub fn of(pf: &PlatformState) -> Self {
        Self {
            // As lanes would (`crate::lanes::rotation` is nalgebra's arithmetic).
            r_c: crate::lanes::rotation(&pf.q_wc.coords.into()),
            p: pf.p_w.map(Into::into),
            w: pf.w_c.map(Into::into),
        }
    }
}

/// `Φ`'s time derivatives order by order, for a controller that solves for one derivative of
/// `q` at each order (the dynamic feedback linearisation of `hitch-control::tether_dfl`).
///
/// The controller needs `q̈` from `Φ = f`, then `q⃛` from `Φ̇ = ḟ`, then `Φ̈` with `q⁗ = 0`. Each
/// derivative is affine in its top input with the same matrix (the module docs of
/// [`crate::tether`]):
///
/// ```text
/// Φ⁽ⁿ⁾ = ∂Φ/∂q̈ · q⁽ⁿ⁺²⁾ + Φ⁽ⁿ⁾|_{q⁽ⁿ⁺²⁾ = 0}
/// ```
///
/// Three jet evaluations of 3, 4 and 5 coefficients give the three parts, and a product of jets
/// of `N` coefficients costs `N (N + 1)/2` coefficient products: 6 + 10 + 15 in all.
/// [`ThrustSeries`] evaluates the jets once, coefficient by coefficient (every jet recurrence
/// computes coefficient `k` from coefficients `≤ k` only, Griewank & Walther ch. 13): it
/// computes coefficient `k` of every intermediate with `q`'s coefficient `k` zero, hands back
/// `Φ⁽ᵏ⁻²⁾` without its top term, and when told `q⁽ᵏ⁾` adds that coefficient's part, which is
/// linear in it with coefficients fixed by the values at order 0:
///
/// ```text
/// Δ(sin φ)ₖ = cos φ₀ Δφₖ,  Δ(cos φ)ₖ = −sin φ₀ Δφₖ   (likewise δ)
/// Δdₖ = ∂d/∂φ Δφₖ + ∂d/∂δ Δδₖ
/// Δ(R_C d)ₖ = R_C(t₀) Δdₖ,  Δ(p_R)ₖ = R_C(t₀) J_q Δqₖ,  Δ(f_L)ₖ₋₂ = J̄_W (k − 1) k Δlₖ
/// ```
///
/// and, in the transport `u = R_C v` (the recursion of [`crate::jet::AttitudeJet`], `vⱼ₊₁ = ω
/// × vⱼ + v̇ⱼ`), `Δ(vⱼ)ₖ₋ⱼ = k!/(k − j)! Δdₖ`. The cost is one evaluation of 15 plus those
/// corrections. The results are the three jets' to round-off (a test holds them to each
/// other).
///
/// In `f64` or, for four vehicles at once, in lanes ([`crate::lanes`]; each lane is its
/// vehicle's `f64` series bit for bit).
///
/// ```
/// use hitch_core::tether::{
///     LinkTrig, PlatformState, SeriesModel, SeriesPlatform, TetherModel, ThrustSeries,
///     link_direction, thrust_sensitivity,
/// };
/// use nalgebra::{Matrix3, UnitQuaternion, Vector3};
///
/// let m = TetherModel::paper();
/// let pf = PlatformState::at_rest(Vector3::zeros(), UnitQuaternion::identity());
/// let (q, q_dot) = (Vector3::new(2.0, 1.2, 0.1), Vector3::zeros());
/// let a_inv = thrust_sensitivity(&m, &q, &Matrix3::identity()).try_inverse().unwrap();
/// let trig = LinkTrig::new(&q);
/// let mut s = ThrustSeries::new(
///     &SeriesModel::of(&m), &q.into(), &q_dot.into(), (trig.phi, trig.delta), &SeriesPlatform::of(&pf),
/// );
/// // The thrust vector f asks for q̈ = A⁻¹ (f − Φ|_{q̈=0}): weight and the winch's steady pull
/// // hold the link still.
/// let f = Vector3::z() * (m.mass * m.gravity) + link_direction(q.y, q.z) * m.steady_link_force();
/// let q_ddot = a_inv * (f - Vector3::from(s.without_top()));
/// assert!(q_ddot.norm() < 1e-12);
/// s.set_top(&q_ddot.into());
/// // Then Φ̇ without its q⃛ term: zero, nothing moves.
/// assert!(Vector3::from(s.without_top()).norm() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct ThrustSeries<S = f64> {
    model: SeriesModel<S>,
    /// `R_C(t₀)` and `ω_C`'s Taylor coefficients (in `F_C`).
    r0: [V3<S>; 3],
    w: [V3<S>; ORDER - 1],
    /// `p_C`'s Taylor coefficients.
    p_c: [V3<S>; ORDER],
    /// `q`'s Taylor coefficients known so far (zero beyond).
    q: [V3<S>; ORDER],
    /// Taylor coefficients of `sin φ, cos φ, sin δ, cos δ`.
    sp: [S; ORDER],
    cp: [S; ORDER],
    sd: [S; ORDER],
    cd: [S; ORDER],
    /// `v[j][i]`: coefficient `i` of the transport's `vⱼ` (`v₀ = d_C`), for `i + j < ORDER`.
    v: [[V3<S>; ORDER]; ORDER],
    /// `R_C d_C`, `p_R` and `f_L`, Taylor coefficients.
    d_w: [V3<S>; ORDER],
    p_r: [V3<S>; ORDER],
    f_l: [S; ORDER],
    /// `∂d_C/∂φ`, `∂d_C/∂δ` at `t₀`.
    d_phi: V3<S>,
    d_delta: V3<S>,
    /// The coefficient of `q` to be found next (2, 3, 4; 5 when done), and whether its part
    /// without it is computed.
    k: usize,
    ready: bool,
}

impl<S: Real> ThrustSeries<S> {
    /// At the link coordinates `q`, `q̇` (with `trig = ((sin φ, cos φ), (sin δ, cos δ))`, as
    /// [`LinkTrig::new`] gives them) on the platform `pf`: the part of `Φ` known before `q̈`.
    pub fn new(
        model: &SeriesModel<S>,
        q: &V3<S>,
        q_dot: &V3<S>,
        trig: ((S, S), (S, S)),
        pf: &SeriesPlatform<S>,
    ) -> Self {
        let ((sp0, cp0), (sd0, cd0)) = trig;
        let z = S::splat(0.0);
        let z3 = [z; 3];
        let mut qs = [z3; ORDER];
        qs[0] = *q;
        qs[1] = *q_dot;
        let mut s = Self {
            model: *model,
            r0: pf.r_c,
            w: std::array::from_fn(|k| scale(&pf.w[k], S::splat(1.0 / FACT[k]))),
            p_c: std::array::from_fn(|k| scale(&pf.p[k], S::splat(1.0 / FACT[k]))),
            q: qs,
            sp: [sp0, z, z, z, z],
            cp: [cp0, z, z, z, z],
            sd: [sd0, z, z, z, z],
            cd: [cd0, z, z, z, z],
            v: [[z3; ORDER]; ORDER],
            d_w: [z3; ORDER],
            p_r: [z3; ORDER],
            f_l: [z; ORDER],
            d_phi: [-(cd0 * sp0), z, cd0 * cp0],
            d_delta: [-(sd0 * cp0), -cd0, -(sd0 * sp0)],
            k: 0,
            ready: false,
        };
        s.coefficient::<0>();
        s.coefficient::<1>();
        s.k = 2;
        s
    }

    /// Coefficient `K` of every intermediate from `q`'s coefficients `≤ K` as they stand (the
    /// order a constant, so that every loop unrolls).
    #[inline(always)]
    fn coefficient<const K: usize>(&mut self) {
        let k = K;
        if k > 0 {
            // The sine-cosine recurrence of crate::jet, for φ and δ at once.
            let z = S::splat(0.0);
            let (mut a_p, mut b_p, mut a_d, mut b_d) = (z, z, z, z);
            for j in 1..=k {
                let jj = S::splat(j as f64);
                let (up, ud) = (jj * self.q[j][1], jj * self.q[j][2]);
                a_p += up * self.cp[k - j];
                b_p += up * self.sp[k - j];
                a_d += ud * self.cd[k - j];
                b_d += ud * self.sd[k - j];
            }
            let inv = S::splat(1.0 / k as f64);
            self.sp[k] = a_p * inv;
            self.cp[k] = -b_p * inv;
            self.sd[k] = a_d * inv;
            self.cd[k] = -b_d * inv;
        }
        let (mut dx, mut dz) = (self.cd[0] * self.cp[k], self.cd[0] * self.sp[k]);
        for i in 1..=k {
            dx += self.cd[i] * self.cp[k - i];
            dz += self.cd[i] * self.sp[k - i];
        }
        self.v[0][k] = [dx, -self.sd[k], dz];
        // The transport's diagonal j + i = k: vⱼ's coefficient i = Σₘ ωₘ × vⱼ₋₁,ᵢ₋ₘ + (i + 1)
        // vⱼ₋₁,ᵢ₊₁.
        for j in 1..=k {
            let i = k - j;
            let mut s = scale(&self.v[j - 1][i + 1], S::splat((i + 1) as f64));
            for m in 0..=i {
                s = add(&s, &cross(&self.w[m], &self.v[j - 1][i - m]));
            }
            self.v[j][i] = s;
        }
        self.d_w[k] = scale(&mat_vec(&self.r0, &self.v[k][0]), S::splat(1.0 / FACT[k]));
        let mut p = self.p_c[k];
        for i in 0..=k {
            p = add(&p, &scale(&self.d_w[k - i], self.q[i][0]));
        }
        self.p_r[k] = p;
    }

    /// `f_L`'s coefficient `n = k − 2` from `l`'s coefficient `k` as it stands.
    #[inline(always)]
    fn link_force(&mut self, n: usize) {
        let nn = S::splat(((n + 1) * (n + 2)) as f64);
        let f = self.model.jbar * nn * self.q[n + 2][0];
        self.f_l[n] = if n == 0 { f - self.model.taubar } else { f };
    }

    /// `Φ⁽ⁿ⁾` with `q⁽ⁿ⁺²⁾ = 0`, for the next order `n` (0, 1, 2 in turn: the first call gives
    /// `Φ` without its `q̈` term; after [`Self::set_top`] the next gives `Φ̇` without `q⃛`'s).
    /// Calling it again before `set_top` gives the same value.
    ///
    /// # Panics
    /// After `Φ̈`'s order is set: the series holds no higher order.
    pub fn without_top(&mut self) -> V3<S> {
        match self.k {
            2 => self.without_top_at::<2>(),
            3 => self.without_top_at::<3>(),
            4 => self.without_top_at::<4>(),
            _ => panic!("ThrustSeries holds Φ to its 2nd derivative only"),
        }
    }

    /// [`Self::without_top`] at `q`'s coefficient `K`.
    #[inline(always)]
    fn without_top_at<const K: usize>(&mut self) -> V3<S> {
        let k = K;
        if !self.ready {
            self.coefficient::<K>();
            self.ready = true;
        }
        let n = k - 2;
        let nn = S::splat(((n + 1) * (n + 2)) as f64);
        self.link_force(n);
        let mut phi = scale(&self.p_r[k], self.model.mass * nn);
        if n == 0 {
            phi[2] += self.model.mass * self.model.gravity;
        }
        for i in 0..=n {
            phi = add(&phi, &scale(&self.d_w[n - i], self.f_l[i]));
        }
        scale(&phi, S::splat(FACT[n]))
    }

    /// Set `q⁽ⁿ⁺²⁾` (the top input of the order [`Self::without_top`] gave last): the series
    /// moves on to the next order.
    ///
    /// # Panics
    /// As [`Self::without_top`].
    pub fn set_top(&mut self, q_top: &V3<S>) {
        match self.k {
            2 => self.set_top_at::<2>(q_top),
            3 => self.set_top_at::<3>(q_top),
            4 => self.set_top_at::<4>(q_top),
            _ => panic!("ThrustSeries holds Φ to its 2nd derivative only"),
        }
    }

    /// [`Self::set_top`] at `q`'s coefficient `K`.
    #[inline(always)]
    fn set_top_at<const K: usize>(&mut self, q_top: &V3<S>) {
        let k = K;
        if !self.ready {
            self.coefficient::<K>();
        }
        let dq = scale(q_top, S::splat(1.0 / FACT[k]));
        let (dl, dphi, ddelta) = (dq[0], dq[1], dq[2]);
        self.q[k] = dq;
        self.sp[k] += dphi * self.cp[0];
        self.cp[k] = self.cp[k] - dphi * self.sp[0];
        self.sd[k] += ddelta * self.cd[0];
        self.cd[k] = self.cd[k] - ddelta * self.sd[0];
        let dd = add(&scale(&self.d_phi, dphi), &scale(&self.d_delta, ddelta));
        let mut f = 1.0;
        for j in 0..=k {
            self.v[j][k - j] = add(&self.v[j][k - j], &scale(&dd, S::splat(f)));
            f *= (k - j) as f64;
        }
        let dd_w = mat_vec(&self.r0, &dd);
        self.d_w[k] = add(&self.d_w[k], &dd_w);
        self.p_r[k] = add(&self.p_r[k], &add(&scale(&dd_w, self.q[0][0]), &scale(&self.d_w[0], dl)));
        self.link_force(k - 2);
        self.k += 1;
        self.ready = false;
    }
}

/// The f64 series at `q`, `q̇` on the platform `pf` for `model` (nalgebra's types): what a
/// test or a one-off evaluation wants.
pub fn thrust_series(
    model: &TetherModel,
    q: &nalgebra::Vector3<f64>,
    q_dot: &nalgebra::Vector3<f64>,
    pf: &PlatformState,
) -> ThrustSeries<f64> {
    let trig = LinkTrig::new(q);
    ThrustSeries::new(
        &SeriesModel::of(model),
        &(*q).into(),
        &(*q_dot).into(),
        (trig.phi, trig.delta),
        &SeriesPlatform::of(pf),
    )
}

#[cfg(test)]
mod tests {
    use super::super::{thrust_sensitivity_at, thrust_vector_at};
    use super::*;
    use crate::jet::Jet;
    use nalgebra::{UnitQuaternion, Vector3};

    /// A platform in motion and link coordinates from a small deterministic sequence.
    fn case(i: usize) -> (PlatformState, [Vector3<f64>; ORDER]) {
        let mut s = 0.1234 + i as f64 * 0.618;
        let mut r = || {
            s = (s * 9301.0 + 0.49297).fract();
            2.0 * s - 1.0
        };
        let q_wc = UnitQuaternion::from_euler_angles(0.3 * r(), 0.3 * r(), 3.0 * r());
        let mut v = |a: f64| Vector3::new(r() * a, r() * a, r() * a);
        let pf = PlatformState {
            p_w: [v(3.0), v(1.0), v(1.0), v(0.5), v(0.2)],
            q_wc,
            w_c: [v(0.5), v(0.3), v(0.1), v(0.05)],
        };
        let mut q = [v(1.0), v(0.5), v(0.5), v(0.5), v(0.5)];
        q[0].x = 1.0 + 2.0 * q[0].x.abs();
        (pf, q)
    }

    #[test]
    fn the_series_order_by_order_is_the_three_jets() {
        // The controller's old path: Φ from jets of 3, 4, 5 coefficients with the top input
        // zero; the series must give the same three vectors, and the top term must enter
        // through ∂Φ/∂q̈ (measured: within 7e-16 and 9e-16 relative over these 200 cases).
        let m = TetherModel::paper();
        for i in 0..200 {
            let (pf, q) = case(i);
            let trig = LinkTrig::new(&q[0]);
            let z = Vector3::zeros();
            let (p5, r5) = (pf.position_jet(), pf.attitude_jet::<ORDER>());
            let (p3, r3) = (p5.truncate::<3>(), pf.attitude_jet::<3>());
            let (p4, r4) = (p5.truncate::<4>(), pf.attitude_jet::<4>());
            let j0 = thrust_vector_at(&m, &Jet::from_derivatives([q[0], q[1], z]), &trig, &p3, &r3);
            let j1 = thrust_vector_at(&m, &Jet::from_derivatives([q[0], q[1], q[2], z]), &trig, &p4, &r4);
            let j2 =
                thrust_vector_at(&m, &Jet::from_derivatives([q[0], q[1], q[2], q[3], z]), &trig, &p5, &r5);
            let full = thrust_vector_at(&m, &Jet::from_derivatives(q), &trig, &p5, &r5);
            let a = thrust_sensitivity_at(&m, q[0].x, &trig, &pf.q_wc.to_rotation_matrix().into_inner());
            let mut s = thrust_series(&m, &q[0], &q[1], &pf);
            let expect = [j0.thrust.value(), j1.thrust.derivative(1), j2.thrust.derivative(2)];
            let whole = [full.thrust.value(), full.thrust.derivative(1), full.thrust.derivative(2)];
            for n in 0..3 {
                let b = Vector3::from(s.without_top());
                assert_eq!(b, Vector3::from(s.without_top()), "case {i}: asking twice changes nothing");
                let scale = 1.0 + expect[n].norm();
                assert!((b - expect[n]).norm() < 4e-15 * scale, "case {i}, order {n}: {b} vs {}", expect[n]);
                let with_top = b + a * q[n + 2];
                assert!((with_top - whole[n]).norm() < 4e-15 * scale, "case {i}, order {n}: top term");
                s.set_top(&q[n + 2].into());
            }
        }
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn each_lane_of_a_series_in_lanes_is_its_f64_series_bit_for_bit() {
        use crate::lanes::{LANES, Lanes, gather};
        let m = TetherModel::paper();
        for b in 0..50 {
            let cases: [_; LANES] = std::array::from_fn(|l| case(LANES * b + l));
            let lone: [[[f64; 3]; 3]; LANES] = std::array::from_fn(|l| {
                let (pf, q) = &cases[l];
                let mut s = thrust_series(&m, &q[0], &q[1], pf);
                std::array::from_fn(|n| {
                    let v = s.without_top();
                    s.set_top(&q[n + 2].into());
                    v
                })
            });
            let v3 = |f: &dyn Fn(usize) -> [f64; 3]| gather(f);
            let pfs = cases.map(|(pf, _)| SeriesPlatform::of(&pf));
            let lanes_pf = SeriesPlatform::<Lanes> {
                r_c: std::array::from_fn(|i| v3(&|l| pfs[l].r_c[i])),
                p: std::array::from_fn(|k| v3(&|l| pfs[l].p[k])),
                w: std::array::from_fn(|k| v3(&|l| pfs[l].w[k])),
            };
            let sm = SeriesModel::of(&m);
            let lm = SeriesModel::<Lanes> {
                mass: Lanes::splat(sm.mass),
                jbar: Lanes::splat(sm.jbar),
                taubar: Lanes::splat(sm.taubar),
                gravity: Lanes::splat(sm.gravity),
            };
            let qk = |k: usize| v3(&|l| cases[l].1[k].into());
            let trig: [LinkTrig; LANES] = std::array::from_fn(|l| LinkTrig::new(&cases[l].1[0]));
            let tl = |f: &dyn Fn(&LinkTrig) -> f64| Lanes::new(std::array::from_fn(|l| f(&trig[l])));
            let tr = ((tl(&|t| t.phi.0), tl(&|t| t.phi.1)), (tl(&|t| t.delta.0), tl(&|t| t.delta.1)));
            let mut s = ThrustSeries::new(&lm, &qk(0), &qk(1), tr, &lanes_pf);
            for n in 0..3 {
                let v = s.without_top().map(|c| c.to_array());
                s.set_top(&qk(n + 2));
                for l in 0..LANES {
                    for i in 0..3 {
                        assert_eq!(
                            v[i][l].to_bits(),
                            lone[l][n][i].to_bits(),
                            "batch {b}, lane {l}, order {n}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    #[should_panic(expected = "2nd derivative only")]
    fn the_series_ends_at_the_second_derivative() {
        let (pf, q) = case(0);
        let mut s = thrust_series(&TetherModel::paper(), &q[0], &q[1], &pf);
        for n in 0..3 {
            s.set_top(&q[n + 2].into());
        }
        s.without_top();
    }
}
