//! The `[cooperative]` section as the file has it, and its checks; see the parent module.

use crate::fields::{at, v3};
use hitch_control::cooperative::{
    CableFeedforward, CableGains, CableModel, CooperativeModel, Distribution, PayloadGains, TensionBounds,
};
use hitch_core::ParamError;
use hitch_core::error::{check_non_negative, check_positive, check_vec3};
use hitch_dynamics::cooperative::{Cable, Cooperative, CooperativeParams, CooperativeState, Payload};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_sim::SimError;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// `[cooperative]`; see the module docs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CooperativeSpec {
    /// Payload mass `m_L` (kg).
    pub payload_mass: f64,
    /// Payload inertia about its centre of mass, the diagonal in the payload frame (kg·m²);
    /// absent: a point mass (then every cable holds the centre, `attach = [0, 0, 0]`).
    #[serde(default)]
    pub payload_inertia: Option<[f64; 3]>,
    /// The payload's half extents in its frame (m): a box the attachment points must lie in,
    /// and its size in the 3-D view; absent: the attachments' bounding box.
    #[serde(default)]
    pub payload_extent: Option<[f64; 3]>,
    /// The controller's payload mass (kg; a model error); default the payload's.
    #[serde(default)]
    pub model_payload_mass: Option<f64>,
    /// The cables, one per vehicle (`[[cooperative.cables]]`).
    pub cables: Vec<CableSpec>,
    /// One vehicle preset per cable (`"snapdragonfly"`, …); absent: `[vehicle]` for each.
    #[serde(default)]
    pub vehicles: Vec<String>,
    /// The payload's start (m); absent: hanging still at the reference's start. Below the
    /// hanging position the cables start slack (the vehicles hover above the reference's start).
    #[serde(default)]
    pub payload_start: Option<[f64; 3]>,
    /// A level ground under a point-mass payload at this height (m): the payload lands on it
    /// and rests there until its cables lift it (`payload_start` on it: it starts resting);
    /// absent: no ground.
    #[serde(default)]
    pub ground: Option<f64>,
    /// How the cooperative controller splits the payload's wrench.
    #[serde(default)]
    pub distribution: DistributionSpec,
    /// What the cooperative controller's cable law feeds forward: `"none"` (RotorTM's law, the
    /// default) or `"flatness"` (the cables' rate and acceleration along the reference by the
    /// payload–cable flatness map, hitch's).
    #[serde(default = "no_feedforward")]
    pub feedforward: String,
    /// The cooperative controller's gains.
    #[serde(default)]
    pub gains: GainsSpec,
    /// Scoring.
    #[serde(default)]
    pub score: ScoreSpec,
}

/// `[[cooperative.cables]]`.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CableSpec {
    /// Attachment point on the payload, payload frame (m).
    pub attach: [f64; 3],
    /// Length (m).
    pub length: f64,
}

/// `[cooperative.distribution]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DistributionSpec {
    /// `"pseudo_inverse"` (RotorTM's, the default) or `"bounded"` (hitch's).
    #[serde(rename = "type", default = "pseudo_inverse")]
    pub kind: String,
    /// Least upward pull per cable (N, `bounded`).
    #[serde(default = "t_min")]
    pub t_min: f64,
    /// Largest tension per cable (N, `bounded`).
    #[serde(default = "t_max")]
    pub t_max: f64,
    /// Largest cable angle from the vertical (deg, `bounded`).
    #[serde(default = "max_angle")]
    pub max_angle_deg: f64,
}

fn no_feedforward() -> String {
    "none".into()
}
fn pseudo_inverse() -> String {
    "pseudo_inverse".into()
}
fn t_min() -> f64 {
    0.1
}
fn t_max() -> f64 {
    10.0
}
fn max_angle() -> f64 {
    60.0
}

impl Default for DistributionSpec {
    fn default() -> Self {
        Self { kind: pseudo_inverse(), t_min: t_min(), t_max: t_max(), max_angle_deg: max_angle() }
    }
}

/// `[cooperative.gains]`: RotorTM's for the triangular payload and the snapdragonfly by default.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GainsSpec {
    /// Payload position gain (1/s²).
    pub payload_kp: [f64; 3],
    /// Payload velocity gain (1/s).
    pub payload_kd: [f64; 3],
    /// Payload attitude gain (N·m/rad).
    pub payload_kr: [f64; 3],
    /// Payload rate gain (N·m·s/rad).
    pub payload_kw: [f64; 3],
    /// Cable direction gain (1/s²).
    pub cable_kxi: [f64; 3],
    /// Cable rate gain (1/s).
    pub cable_kw: [f64; 3],
    /// Vehicle attitude gain (N·m/rad).
    pub vehicle_kr: [f64; 3],
    /// Vehicle rate gain (N·m·s/rad).
    pub vehicle_kw: [f64; 3],
}

impl Default for GainsSpec {
    fn default() -> Self {
        let p = PayloadGains::rotortm_triangle();
        let c = CableGains::rotortm_snapdragonfly();
        let a = |v: Vector3<f64>| [v.x, v.y, v.z];
        Self {
            payload_kp: a(p.kp),
            payload_kd: a(p.kd),
            payload_kr: a(p.kr),
            payload_kw: a(p.kw),
            cable_kxi: a(c.kxi),
            cable_kw: a(c.kw),
            vehicle_kr: a(c.kr),
            vehicle_kw: a(c.kom),
        }
    }
}

/// `[cooperative.score]`.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreSpec {
    /// The payload's error and the tensions are scored from this time (s).
    pub from: f64,
}

impl Default for ScoreSpec {
    fn default() -> Self {
        Self { from: 0.0 }
    }
}

/// A validated `[cooperative]` section: what a run needs.
#[derive(Debug, Clone)]
pub struct CooperativeSetup {
    /// The plant.
    pub plant: Cooperative,
    /// The cooperative controller's model, gains and split.
    pub model: CooperativeModel,
    /// Payload gains.
    pub payload_gains: PayloadGains,
    /// Cable and vehicle gains.
    pub cable_gains: CableGains,
    /// The split.
    pub distribution: Distribution,
    /// The cable law's feedforward.
    pub feedforward: CableFeedforward,
    /// The payload's half extents (m).
    pub extent: Vector3<f64>,
    /// The section as loaded.
    pub spec: CooperativeSpec,
    /// Whether the cooperative controller flies it (else a generic stack on each vehicle).
    pub own: bool,
}

impl CooperativeSpec {
    /// Validate the section against the vehicle of `[vehicle]` and build the plant and the
    /// controller's model.
    pub fn build(&self, vehicle: &MultirotorParams, gravity: f64) -> Result<CooperativeSetup, SimError> {
        check_positive("cooperative.payload_mass", self.payload_mass)?;
        let n = self.cables.len();
        if n == 0 {
            return Err(ParamError::new(
                "cooperative.cables",
                "none",
                "one [[cooperative.cables]] per vehicle",
            )
            .into());
        }
        if !self.vehicles.is_empty() && self.vehicles.len() != n {
            return Err(ParamError::new(
                "cooperative.vehicles",
                format!("{} presets", self.vehicles.len()),
                format!("one per cable: {n} ([[cooperative.cables]])"),
            )
            .into());
        }
        let mut vparams = Vec::with_capacity(n);
        for i in 0..n {
            let p = match self.vehicles.get(i) {
                None => vehicle.clone(),
                Some(name) => params::by_name(name).ok_or_else(|| {
                    ParamError::new(
                        format!("cooperative.vehicles[{i}]"),
                        format!("{name:?}"),
                        format!("one of {:?}", params::PRESETS),
                    )
                })?,
            };
            vparams.push(p);
        }
        let inertia = match self.payload_inertia {
            None => Matrix3::zeros(),
            Some(d) => {
                for (k, v) in d.iter().enumerate() {
                    check_positive(&format!("cooperative.payload_inertia[{k}]"), *v)?;
                }
                Matrix3::from_diagonal(&v3(d))
            }
        };
        let payload = Payload { mass: self.payload_mass, inertia };
        let cables: Vec<Cable> =
            self.cables.iter().map(|c| Cable { attach: v3(c.attach), length: c.length }).collect();
        for (i, c) in cables.iter().enumerate() {
            let at_cable = |e: ParamError| SimError::Param(e.within(&format!("cooperative.cables[{i}]")));
            check_vec3("attach", &c.attach, false).map_err(at_cable)?;
            check_positive("length", c.length).map_err(at_cable)?;
            if payload.is_point_mass() && c.attach != Vector3::zeros() {
                return Err(ParamError::new(
                    format!("cooperative.cables[{i}].attach"),
                    format!("{:?}", self.cables[i].attach),
                    "[0, 0, 0]: a point-mass payload (no payload_inertia) is held at its centre",
                )
                .into());
            }
        }
        // The payload's box: given, or the attachments' bounding box.
        let extent = match self.payload_extent {
            Some(e) => {
                for (k, v) in e.iter().enumerate() {
                    check_non_negative(&format!("cooperative.payload_extent[{k}]"), *v)?;
                }
                v3(e)
            }
            None => cables.iter().fold(Vector3::zeros(), |m, c| m.zip_map(&c.attach.abs(), f64::max)),
        };
        for (i, c) in cables.iter().enumerate() {
            if (0..3).any(|k| c.attach[k].abs() > extent[k] * (1.0 + 1e-9) + 1e-12) {
                return Err(ParamError::new(
                    format!("cooperative.cables[{i}].attach"),
                    format!("{:?}", self.cables[i].attach),
                    format!(
                        "on the payload: within its half extents {:?} m (cooperative.payload_extent)",
                        extent.as_slice()
                    ),
                )
                .into());
            }
        }
        // Each vehicle clears the payload and the others when hanging: a cable at least the
        // vehicle's rotor span long, and the vehicles (over their attachments) a rotor span
        // apart.
        for (i, (c, p)) in cables.iter().zip(&vparams).enumerate() {
            let span = 2.0 * p.arm_length;
            if c.length < span {
                return Err(ParamError::new(
                    format!("cooperative.cables[{i}].length"),
                    format!("{} m", c.length),
                    format!("at least the vehicle's rotor span, {span} m (2 × arm_length), so it clears the payload"),
                )
                .into());
            }
        }
        for i in 0..n {
            for j in 0..i {
                let pi = cables[i].attach + Vector3::z() * cables[i].length;
                let pj = cables[j].attach + Vector3::z() * cables[j].length;
                let need = vparams[i].arm_length + vparams[j].arm_length;
                let d = (pi - pj).norm();
                if d < need {
                    return Err(ParamError::new(
                        format!("cooperative.cables[{i}]"),
                        format!("its vehicle {d:.3} m from vehicle {j}'s when hanging"),
                        format!("at least {need:.3} m (their arm lengths): attachments or lengths that keep the rotors apart"),
                    )
                    .into());
                }
            }
        }
        let vehicles: Vec<Multirotor> = vparams
            .iter()
            .enumerate()
            .map(|(i, p)| {
                Multirotor::new(p.clone())
                    .map_err(|e| SimError::Param(e.within(&format!("cooperative.vehicles[{i}]"))))
            })
            .collect::<Result<_, _>>()?;
        let mut plant = Cooperative::new(vehicles, CooperativeParams { payload, cables: cables.clone() })
            .map_err(at("cooperative"))?;
        if let Some(h) = self.ground {
            plant = plant.with_ground(h).map_err(at("cooperative"))?;
        }
        let model_mass = self.model_payload_mass.unwrap_or(self.payload_mass);
        check_positive("cooperative.model_payload_mass", model_mass)?;
        let model = CooperativeModel {
            payload_mass: model_mass,
            cables: cables
                .iter()
                .zip(&vparams)
                .map(|(c, p)| CableModel {
                    vehicle_mass: p.mass,
                    vehicle_inertia: p.inertia,
                    attach: c.attach,
                    length: c.length,
                })
                .collect(),
            gravity,
        };
        let g = &self.gains;
        let payload_gains = PayloadGains {
            kp: v3(g.payload_kp),
            kd: v3(g.payload_kd),
            kr: v3(g.payload_kr),
            kw: v3(g.payload_kw),
        };
        let cable_gains = CableGains {
            kxi: v3(g.cable_kxi),
            kw: v3(g.cable_kw),
            kr: v3(g.vehicle_kr),
            kom: v3(g.vehicle_kw),
        };
        for (name, v) in [
            ("payload_kp", g.payload_kp),
            ("payload_kd", g.payload_kd),
            ("payload_kr", g.payload_kr),
            ("payload_kw", g.payload_kw),
            ("cable_kxi", g.cable_kxi),
            ("cable_kw", g.cable_kw),
            ("vehicle_kr", g.vehicle_kr),
            ("vehicle_kw", g.vehicle_kw),
        ] {
            for (k, x) in v.iter().enumerate() {
                check_non_negative(&format!("cooperative.gains.{name}[{k}]"), *x)?;
            }
        }
        let d = &self.distribution;
        let distribution = match d.kind.as_str() {
            "pseudo_inverse" => Distribution::PseudoInverse,
            "bounded" => {
                let b =
                    TensionBounds { t_min: d.t_min, t_max: d.t_max, max_angle: d.max_angle_deg.to_radians() };
                b.validate().map_err(at("cooperative.distribution"))?;
                Distribution::Bounded(b)
            }
            other => {
                return Err(ParamError::new(
                    "cooperative.distribution.type",
                    format!("{other:?}"),
                    "\"pseudo_inverse\" (RotorTM's) or \"bounded\" (hitch's)",
                )
                .into());
            }
        };
        let feedforward = match self.feedforward.as_str() {
            "none" => CableFeedforward::None,
            "flatness" => CableFeedforward::Flatness,
            other => {
                return Err(ParamError::new(
                    "cooperative.feedforward",
                    format!("{other:?}"),
                    "\"none\" (RotorTM's cable law) or \"flatness\" (the payload–cable flatness map's)",
                )
                .into());
            }
        };
        check_non_negative("cooperative.score.from", self.score.from)?;
        Ok(CooperativeSetup {
            plant,
            model,
            payload_gains,
            cable_gains,
            distribution,
            feedforward,
            extent,
            spec: self.clone(),
            own: true,
        })
    }
}

impl CooperativeSetup {
    /// The state at the start: the payload hanging still at `p0` (or at `payload_start`, the
    /// vehicles then over `p0`'s hanging positions and the cables slack where the payload is
    /// nearer than their length).
    pub fn initial_state(&self, p0: &Vector3<f64>) -> Result<CooperativeState, SimError> {
        let mut x = self.plant.hanging_state(*p0).ok_or_else(|| {
            ParamError::new(
                "cooperative.cables",
                "vertical cables cannot hold the payload level",
                "attachments around the payload's centre of mass",
            )
        })?;
        let ground = self.plant.ground();
        let Some(start) = self.spec.payload_start else {
            if let Some(h) = ground
                && p0.z < h
            {
                return Err(ParamError::new(
                    "reference",
                    format!("starting at height {} m", p0.z),
                    format!("at or above cooperative.ground ({h} m), or a cooperative.payload_start on it"),
                )
                .into());
            }
            return Ok(x);
        };
        let start = v3(start);
        check_vec3("cooperative.payload_start", &start, false)?;
        if let Some(h) = ground
            && start.z < h - 1e-9
        {
            return Err(ParamError::new(
                "cooperative.payload_start",
                format!("{:?}", start.as_slice()),
                format!("at or above cooperative.ground ({h} m)"),
            )
            .into());
        }
        let g = hitch_core::GRAVITY;
        for i in 0..x.vehicles.len() {
            let (p, _) = self.plant.vehicle_pv(&x, i);
            x.vehicles[i].x = p;
            x.vehicles[i].v = Vector3::zeros();
        }
        x.x_l = start;
        if let Some(h) = ground
            && start.z <= h + 1e-9
        {
            x.x_l.z = h;
            x.grounded = true;
        }
        for i in 0..x.vehicles.len() {
            let l = self.plant.params().cables[i].length;
            let (a, _) = self.plant.attachment(&x, i);
            let d = (a - x.vehicles[i].x).norm();
            if d > l * (1.0 + 1e-9) {
                return Err(ParamError::new(
                    "cooperative.payload_start",
                    format!("{:?} (cable {i} would span {d:.3} m)", start.as_slice()),
                    format!("within every cable's reach of its vehicle over the reference's start (cable {i}: {l} m)"),
                )
                .into());
            }
            if d >= l * (1.0 - 1e-9) {
                let xi = (a - x.vehicles[i].x) / d;
                x.vehicles[i].xi = hitch_core::S2::new(xi).map_err(at("cooperative.payload_start"))?;
                x.vehicles[i].w = Vector3::zeros();
            } else {
                let s = &mut x.vehicles[i];
                s.taut = false;
                s.w = Vector3::zeros();
                // Rotors at the speed that carries the vehicle alone.
                let vp = self.plant.vehicle_models()[i].params();
                let nr = self.plant.vehicle_models()[i].layout().len();
                let speed = (vp.mass * g / (nr as f64 * vp.k_thrust)).sqrt();
                s.rotor_speeds[..nr].fill(speed);
            }
        }
        self.plant.check_state(&x).map_err(at("cooperative"))?;
        Ok(x)
    }
}
