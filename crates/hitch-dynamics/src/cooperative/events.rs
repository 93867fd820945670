//! The hybrid's transitions of a [`Cooperative`] system (module docs of [`super`]): cables going
//! slack when they would push, the perfectly inelastic impulse when slack cables tighten, and a
//! point-mass payload leaving and reaching the ground.

use super::{Cooperative, CooperativeState};
use hitch_core::{Actuation, Environment, PlantEvent, S2};
use nalgebra::{DMatrix, DVector, Vector3};

/// What [`Cooperative::tighten`] did: `(cable, impulse N·s)` pairs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tightening {
    /// The cables made taut, with their impulses.
    pub tightened: Vec<(usize, f64)>,
    /// The cables already taut, with the impulses they carried.
    pub carried: Vec<(usize, f64)>,
    /// Taut cables that went slack (their impulse would have pushed).
    pub slackened: Vec<(usize, f64)>,
    /// Cables asked for that stay slack (closing: their impulse would have pulled them in).
    pub left_slack: Vec<usize>,
    /// The ground's impulse on the payload (N·s, world; zero when the payload is not held by it
    /// after the impulse).
    pub ground_impulse: Vector3<f64>,
    /// Whether the payload rests on the ground after the impulse.
    pub grounded: bool,
}

/// A discrete change [`Cooperative::handle_events`] made.
fn event(kind: &'static str, detail: String, cable: usize, name: &'static str, value: f64) -> PlantEvent {
    PlantEvent::new(kind, detail).with("cable", cable as f64).with(name, value)
}

impl Cooperative {
    /// The perfectly inelastic impulse that makes every cable in `set` stop stretching, applied
    /// to `x` (module docs), with the impulses `λ_i` (N·s) in the order of `set`. The vehicles of
    /// `set` must be slack or taut consistently with `x`; the result holds their velocities in
    /// `v` (and the payload's in `v_l`, `w_l`). With `ground`, three more rows hold the payload
    /// still (the ground's normal and sticking impulses, last in the result, the normal one last
    /// of all: `≥ 0` when the ground pushes).
    fn impulse(&self, x: &mut CooperativeState, set: &[usize], ground: bool) -> Vec<f64> {
        let n = self.vehicles.len();
        let (ml, point) = (self.params.payload.mass, self.params.payload.is_point_mass());
        let rot = x.q_l.to_rotation_matrix().into_inner();
        // ν = [v_L, Ω, v_1 … v_N]; M⁻¹ block diagonal.
        let dim = 6 + 3 * n;
        let mut nu = DVector::zeros(dim);
        nu.fixed_rows_mut::<3>(0).copy_from(&x.v_l);
        nu.fixed_rows_mut::<3>(3).copy_from(&x.w_l);
        for i in 0..n {
            nu.fixed_rows_mut::<3>(6 + 3 * i).copy_from(&self.vehicle_pv(x, i).1);
        }
        let m = set.len() + if ground { 3 } else { 0 };
        let mut rows = DMatrix::zeros(m, dim);
        if ground {
            // −v_L: the payload's approach to the ground (and its slide).
            for k in 0..3 {
                rows[(set.len() + k, k)] = -1.0;
            }
        }
        for (r, &i) in set.iter().enumerate() {
            let (xi, _, _) = self.separation(x, i);
            let rho = self.params.cables[i].attach;
            // ξᵀ(v_L − R [ρ]× Ω − v_i) = ξᵀ v_L + (ρ × Rᵀξ)ᵀ Ω − ξᵀ v_i.
            let rot_part = rho.cross(&(rot.transpose() * xi));
            for k in 0..3 {
                rows[(r, k)] = xi[k];
                rows[(r, 3 + k)] = if point { 0.0 } else { rot_part[k] };
                rows[(r, 6 + 3 * i + k)] = -xi[k];
            }
        }
        let mut minv_full = DMatrix::zeros(dim, dim);
        for k in 0..3 {
            minv_full[(k, k)] = 1.0 / ml;
        }
        minv_full.view_mut((3, 3), (3, 3)).copy_from(&self.inertia_inv);
        for i in 0..n {
            let mi = 1.0 / self.vehicles[i].params().mass;
            for k in 0..3 {
                minv_full[(6 + 3 * i + k, 6 + 3 * i + k)] = mi;
            }
        }
        let delassus = &rows * &minv_full * rows.transpose();
        let lambda =
            delassus.cholesky().map(|c| c.solve(&(&rows * &nu))).unwrap_or_else(|| DVector::zeros(m));
        let nu = &nu - &minv_full * rows.transpose() * &lambda;
        x.v_l = nu.fixed_rows::<3>(0).into_owned();
        if !point {
            x.w_l = nu.fixed_rows::<3>(3).into_owned();
        }
        for i in 0..n {
            x.vehicles[i].v = nu.fixed_rows::<3>(6 + 3 * i).into_owned();
        }
        lambda.iter().copied().collect()
    }

    /// After a physics step: slacken the cables that would push, lift a grounded payload its
    /// cables pull up, land a payload reaching the ground, make taut the cables that reached
    /// their length (module docs), one event per change (`cable_slack` with `tension_N`,
    /// `cable_taut` with `impulse_Ns`, each with its `cable` index; `payload_liftoff` with
    /// `normal_N`, `payload_touchdown` with `speed_mps`).
    pub fn handle_events(
        &self,
        t: f64,
        x: &mut CooperativeState,
        u: &[Actuation],
        env: &Environment,
        events: &mut Vec<PlantEvent>,
    ) {
        let n = self.vehicles.len();
        loop {
            // Taut to slack, the most negative tension first.
            let d = self.dynamics(x, u, env);
            let worst = (0..n)
                .filter(|&i| x.vehicles[i].taut && d.tensions[i] < 0.0)
                .min_by(|&a, &b| d.tensions[a].total_cmp(&d.tensions[b]));
            if let Some(i) = worst {
                let (p, v) = self.vehicle_pv(x, i);
                let s = &mut x.vehicles[i];
                s.x = p;
                s.v = v;
                s.w = Vector3::zeros();
                s.taut = false;
                events.push(event(
                    "cable_slack",
                    format!(
                        "cable {i} went slack at t = {t:.3} s (its tension would be {:.3} N)",
                        d.tensions[i]
                    ),
                    i,
                    "tension_N",
                    d.tensions[i],
                ));
                continue;
            }
            // Off the ground: the cables pull the payload up harder than it weighs.
            if x.grounded && d.ground_force.z < 0.0 {
                x.grounded = false;
                events.push(
                    PlantEvent::new(
                        "payload_liftoff",
                        format!("the payload left the ground at t = {t:.3} s"),
                    )
                    .with("normal_N", d.ground_force.z),
                );
                continue;
            }
            break;
        }
        // Onto the ground: plastic, the taut cables in the same impulse.
        if let Some(h) = self.ground
            && !x.grounded
            && x.x_l.z <= h
            && x.v_l.z < 0.0
        {
            let speed = x.v_l.norm();
            for i in 0..n {
                let (p, v) = self.vehicle_pv(x, i);
                x.vehicles[i].x = p;
                x.vehicles[i].v = v;
            }
            x.x_l.z = h;
            let out = self.resolve(x, &[], true);
            events.push(
                PlantEvent::new(
                    "payload_touchdown",
                    format!("the payload reached the ground at t = {t:.3} s, {speed:.3} m/s"),
                )
                .with("speed_mps", speed),
            );
            self.slack_events(t, &out, events);
        }
        // Slack to taut: at its length and stretching (one that just went slack sits at its
        // length, moving in).
        let reached: Vec<usize> = (0..n)
            .filter(|&i| {
                let (_, d, rate) = self.separation(x, i);
                !x.vehicles[i].taut && d >= self.params.cables[i].length && rate > 0.0
            })
            .collect();
        if reached.is_empty() {
            return;
        }
        let was_grounded = x.grounded;
        let out = self.tighten(x, &reached);
        self.slack_events(t, &out, events);
        for &(i, lambda) in &out.tightened {
            events.push(event(
                "cable_taut",
                format!("cable {i} became taut at t = {t:.3} s: impulse {lambda:.4} N s"),
                i,
                "impulse_Ns",
                lambda,
            ));
        }
        if was_grounded && !out.grounded {
            events.push(
                PlantEvent::new(
                    "payload_liftoff",
                    format!("the payload was jerked off the ground at t = {t:.3} s"),
                )
                .with("normal_N", 0.0),
            );
        }
    }

    fn slack_events(&self, t: f64, out: &Tightening, events: &mut Vec<PlantEvent>) {
        for &(i, lambda) in &out.slackened {
            events.push(event(
                "cable_slack",
                format!("cable {i} went slack at t = {t:.3} s (in an impulse)"),
                i,
                "impulse_Ns",
                lambda,
            ));
        }
    }

    /// Make the slack cables `reached` taut (each at its length, or just past it): the
    /// perfectly inelastic impulse over every cable taut after it (module docs), the vehicles of
    /// `reached` moved back onto their spheres, the state back in reduced coordinates. A cable
    /// of `reached` whose impulse would pull it in is left slack (it is closing); a taut cable
    /// whose impulse would have to push goes slack; a grounded payload the impulse pulls up
    /// leaves the ground.
    pub fn tighten(&self, x: &mut CooperativeState, reached: &[usize]) -> Tightening {
        let n = self.vehicles.len();
        // Every vehicle in maximal coordinates.
        for i in 0..n {
            let (p, v) = self.vehicle_pv(x, i);
            x.vehicles[i].x = p;
            x.vehicles[i].v = v;
        }
        let ground = x.grounded;
        self.resolve(x, reached, ground)
    }

    /// The impulse over the taut cables, `reached` and (with `ground`) the ground holding the
    /// payload, every vehicle in maximal coordinates on entry; the active set found by dropping
    /// the most negative impulse until none is (a cable's: it goes or stays slack; the ground's
    /// normal one: the payload leaves it).
    fn resolve(&self, x: &mut CooperativeState, reached: &[usize], mut ground: bool) -> Tightening {
        let n = self.vehicles.len();
        let mut reached: Vec<usize> =
            reached.iter().copied().filter(|&i| i < n && !x.vehicles[i].taut).collect();
        let mut out = Tightening::default();
        loop {
            let mut set: Vec<usize> = (0..n).filter(|&i| x.vehicles[i].taut).collect();
            set.extend(&reached);
            let mut trial = x.clone();
            let lambda = self.impulse(&mut trial, &set, ground);
            // Sign-constrained: every cable's, and the ground's normal (the last); its sticking
            // impulses (the two before) take either sign.
            let normal = ground.then_some(set.len() + 2);
            match (0..lambda.len())
                .filter(|&k| (k < set.len() || Some(k) == normal) && lambda[k] < -1e-12)
                .min_by(|&a, &b| lambda[a].total_cmp(&lambda[b]))
            {
                None => {
                    *x = trial;
                    out.tightened = set
                        .iter()
                        .zip(&lambda)
                        .filter(|(i, _)| reached.contains(i))
                        .map(|(i, l)| (*i, *l))
                        .collect();
                    out.carried = set
                        .iter()
                        .zip(&lambda)
                        .filter(|(i, _)| !reached.contains(i))
                        .map(|(i, l)| (*i, *l))
                        .collect();
                    if ground {
                        let k = set.len();
                        out.ground_impulse = Vector3::new(lambda[k], lambda[k + 1], lambda[k + 2]);
                        x.v_l = Vector3::zeros();
                    }
                    break;
                }
                Some(k) if Some(k) == normal => ground = false,
                Some(k) => {
                    let i = set[k];
                    if let Some(pos) = reached.iter().position(|&r| r == i) {
                        reached.remove(pos);
                        out.left_slack.push(i);
                    } else {
                        x.vehicles[i].taut = false;
                        x.vehicles[i].w = Vector3::zeros();
                        out.slackened.push((i, lambda[k]));
                    }
                }
            }
        }
        x.grounded = ground;
        out.grounded = ground;
        // Back to the reduced coordinates: taut cables by their direction and rate, the reached
        // vehicles moved back onto their spheres.
        for i in 0..n {
            if !(x.vehicles[i].taut || reached.contains(&i)) {
                continue;
            }
            let l = self.params.cables[i].length;
            let (a, a_dot) = self.attachment(x, i);
            let r = a - x.vehicles[i].x;
            let xi = r.try_normalize(1e-12).unwrap_or(x.vehicles[i].xi.vec());
            let s = &mut x.vehicles[i];
            s.xi = S2::new(xi).unwrap_or(s.xi);
            s.w = xi.cross(&(a_dot - s.v)) / l;
            s.taut = true;
            s.x = a - xi * l;
        }
        out
    }
}
