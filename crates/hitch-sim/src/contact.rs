//! The harness side of the contact-tool plant ([`hitch_dynamics::contact_tool`]): the force /
//! torque sensor, the haptic master device with a scripted operator that closes the bilateral
//! loop in simulation, and the probe that scores the contact and draws it (Mohammadi, Bicego,
//! Franchi, Barcelli & Prattichizzo, Applied Sciences 11, 8955, 2021; "the paper").
//!
//! - [`ForceTorqueSensor`]: the paper's ATI sensor in the object, the contact wrench with
//!   Gaussian noise while the tool touches (out of contact it reads zero: a tared sensor with
//!   nothing on it); the propellers' "AC part" of the force error is a physical force on the
//!   vehicle, a [`crate::disturbance::ForceProfile::Sine`] in the run's disturbances.
//! - [`Teleoperator`]: a reference source with state producing the master's
//!   [`MasterCommand`]. It integrates the haptic device of eq. (4), `M_m ẍ_m + K_mD ẋ_m = −K_mP
//!   x_m + f_h − f_c`, under the hand force `f_h` of a scripted [`Operator`] and the haptic
//!   feedback of eq. (15), `f_c = K_Ph x_m + K_Dh ẋ_m + K_f^b f + (1 − u) K_p^b ṗ`. The operator
//!   flies the tip to a goal (a velocity command through the device), presses with a
//!   time-varying force once it feels the contact, pulls away, and flies home; the hand is a
//!   spring-damper on the handle towards what the operator wants, with a slow integral (the
//!   operator leaning into the feedback).
//! - [`ContactProbe`]: force tracking in contact (`mean_abs_force_err_n`,
//!   `max_abs_force_err_n`), the free-flight position error (`max_free_flight_pos_err_m`), the
//!   bounces at docking (`contact_bounces`), commands outside eq. (3) after the projection
//!   (`cone_violations`), the tip's sliding (`slip_distance_m`), the cart's travel
//!   (`cart_displacement_m`), contacts lost while the controller thought it pressed
//!   (`contact_losses`) and the position error after the release (`peak_undock_pos_err_m`);
//!   with a wrench observer in the controller, its error against the true contact force in
//!   contact (`rms_observer_err_n`).
//!   It logs `/contact` and draws the tool, the surfaces, the cart, the contact force and the
//!   friction cone.

use crate::SimError;
use crate::log::scene::{Color, Entity};
use crate::log::schema::NUM;
use crate::metrics::Metrics;
use crate::probe::{ChannelId, Probe, ProbeContext, ProbeLog};
use crate::reference::{LoggableReference, ReferenceContext, ReferenceSource};
use crate::rng::SimRng;
use crate::sensors::normal3;
use hitch_core::contact::{ContactMeasurement, ContactSignal, FrictionLimits, MasterCommand};
use hitch_core::error::{check_non_negative, check_positive, check_vec3};
use hitch_core::{FlatReference, ParamError, Plant, Provides, Sensor, SensorContext, SensorOf};
use hitch_dynamics::contact_tool::ContactTool;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// A force/torque sensor on the contact: the wrench with Gaussian noise per component.
/// Defaults: 0.02 N and 0.5 mN·m (an ATI Nano17-class sensor; our choice, the paper names the
/// maker only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceTorqueSensor {
    /// Force noise per component (N).
    pub force_std: f64,
    /// Torque noise per component (N·m).
    pub torque_std: f64,
}

impl Default for ForceTorqueSensor {
    fn default() -> Self {
        Self { force_std: 0.02, torque_std: 5e-4 }
    }
}

impl ForceTorqueSensor {
    /// Check the noise levels.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_non_negative("force_std", self.force_std)?;
        check_non_negative("torque_std", self.torque_std)?;
        Ok(())
    }
}

impl<P: Provides<ContactSignal>> Sensor<P> for ForceTorqueSensor {
    type Out = ContactMeasurement;
    fn sample<R: Rng + ?Sized>(
        &mut self,
        c: &SensorContext<'_, P>,
        rng: &mut R,
    ) -> Option<ContactMeasurement> {
        let mut y = c.plant.signal(c.t, c.x);
        let (nf, nt) = (normal3(rng), normal3(rng));
        if y.in_contact {
            y.force_c += nf * self.force_std;
            y.torque_c += nt * self.torque_std;
        }
        Some(y)
    }
}

impl<P: Provides<ContactSignal>> SensorOf<P> for ForceTorqueSensor {
    type Signal = ContactSignal;
}

impl LoggableReference for MasterCommand {
    /// `None`: the master commands a velocity or a force, not the vehicle's position.
    fn flat(&self) -> Option<FlatReference> {
        None
    }
    /// The operator's goal for the tip, when the source gives one.
    fn logged(&self) -> Option<FlatReference> {
        self.goal_w.map(|p| FlatReference::hover(p, self.yaw))
    }
}

/// The haptic master device (eq. 4) and its haptic feedback (eq. 15), each axis alike.
/// Defaults: an Omega.3-class device (our choice: the paper gives no numbers): 0.3 kg moving,
/// 8 cm of workspace radius, a centring PD of 20 N/m and 2 N·s/m, the haptic PD of 10 N/m and
/// 1 N·s/m, force feedback of 0.5 N per newton on the object and 4 N per m/s of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MasterDevice {
    /// The handle's moving mass `M_m` (kg).
    pub mass: f64,
    /// The device's PD: `K_mP` (N/m).
    pub k_p: f64,
    /// `K_mD` (N·s/m).
    pub k_d: f64,
    /// The haptic feedback's centring PD: `K_Ph` (N/m).
    pub k_hp: f64,
    /// `K_Dh` (N·s/m).
    pub k_hd: f64,
    /// Force feedback `K_f^b` (N on the handle per N on the object).
    pub k_force_fb: f64,
    /// Velocity feedback in free flight `K_p^b` (N per m/s of the vehicle).
    pub k_velocity_fb: f64,
    /// Workspace radius (m): the handle stops there.
    pub workspace: f64,
}

impl Default for MasterDevice {
    fn default() -> Self {
        Self {
            mass: 0.3,
            k_p: 20.0,
            k_d: 2.0,
            k_hp: 10.0,
            k_hd: 1.0,
            k_force_fb: 0.5,
            k_velocity_fb: 4.0,
            workspace: 0.08,
        }
    }
}

impl MasterDevice {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("mass", self.mass)?;
        for (n, v) in [
            ("k_p", self.k_p),
            ("k_d", self.k_d),
            ("k_hp", self.k_hp),
            ("k_hd", self.k_hd),
            ("k_force_fb", self.k_force_fb),
            ("k_velocity_fb", self.k_velocity_fb),
        ] {
            check_non_negative(n, v)?;
        }
        check_positive("workspace", self.workspace)?;
        Ok(())
    }
}

/// A key of the operator's force profile: at `t` seconds after the press begins, the force
/// wanted on the object in `C` (`[f_o, f_t, f_n]`, N); linear between keys.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceKey {
    /// Time from the start of the press (s).
    pub t: f64,
    /// Force in `C` (N).
    pub force: [f64; 3],
}

/// The scripted operator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Operator {
    /// Where the tip should go (m, world): the object's surface.
    pub goal: [f64; 3],
    /// Where the tip goes after the release (m, world).
    pub home: [f64; 3],
    /// The heading the operator holds (rad).
    pub yaw: f64,
    /// Top tip speed the operator asks for (m/s).
    pub speed: f64,
    /// The operator's position gain on the tip error (1/s): speed asked = gain × distance.
    pub approach_gain: f64,
    /// How far past the goal the operator aims on the way in (m, along the approach): an
    /// operator keeps pushing until the contact is felt.
    pub approach_past: f64,
    /// The force on the object the operator feels as contact (N).
    pub feel: f64,
    /// The force profile of the press (keys; the press ends at the last key).
    pub press: Vec<ForceKey>,
    /// The normal force of the pull that releases the contact (N, negative).
    pub release_force: f64,
    /// Release once the contact point has travelled this far from where it touched (m): the
    /// operator pushing a movable object past a line. The press profile's last force is held
    /// until then.
    pub release_travel: Option<f64>,
    /// After the release the operator waits this long out of contact before flying home (s).
    pub release_wait: f64,
    /// The hand's stiffness on the handle (N/m).
    pub hand_stiffness: f64,
    /// The hand's damping (N·s/m).
    pub hand_damping: f64,
    /// The hand's integral gain (1/s): the operator leans into the feedback.
    pub hand_integral: f64,
}

impl Default for Operator {
    fn default() -> Self {
        Self {
            goal: [1.0, 0.0, 0.85],
            home: [0.5, 0.0, 0.85],
            yaw: 0.0,
            speed: 0.15,
            approach_gain: 0.8,
            approach_past: 0.05,
            feel: 0.3,
            press: vec![
                ForceKey { t: 0.0, force: [0.0, 0.0, 0.5] },
                ForceKey { t: 3.0, force: [0.0, 0.0, 1.5] },
                ForceKey { t: 6.0, force: [0.5, 0.3, 2.0] },
                ForceKey { t: 9.0, force: [-0.4, -0.3, 1.5] },
                ForceKey { t: 12.0, force: [0.0, 0.0, 1.0] },
            ],
            release_force: -1.0,
            release_travel: None,
            release_wait: 0.5,
            hand_stiffness: 200.0,
            hand_damping: 8.0,
            hand_integral: 2.0,
        }
    }
}

impl Operator {
    /// Check the script; a press force beyond `max_force` (N) is refused by name.
    pub fn validate(&self, max_force: f64) -> Result<(), ParamError> {
        check_vec3("goal", &Vector3::from(self.goal), false)?;
        check_vec3("home", &Vector3::from(self.home), false)?;
        hitch_core::error::check_finite("yaw", self.yaw)?;
        check_positive("speed", self.speed)?;
        check_positive("approach_gain", self.approach_gain)?;
        check_non_negative("approach_past", self.approach_past)?;
        check_positive("feel", self.feel)?;
        if self.press.is_empty() {
            return Err(ParamError::new("press", "empty", "at least one force key"));
        }
        let mut last = f64::NEG_INFINITY;
        for (i, k) in self.press.iter().enumerate() {
            if !(k.t.is_finite() && k.t > last) || k.t < 0.0 {
                return Err(ParamError::new(format!("press[{i}].t"), k.t, "increasing times from 0 (s)"));
            }
            last = k.t;
            hitch_core::contact::check_force_command(
                &format!("press[{i}].force"),
                &Vector3::from(k.force),
                max_force,
            )?;
        }
        if let Some(d) = self.release_travel {
            check_positive("release_travel", d)?;
        }
        if !(self.release_force.is_finite() && self.release_force < 0.0) {
            return Err(ParamError::new("release_force", self.release_force, "a pull: < 0 (N)"));
        }
        check_non_negative("release_wait", self.release_wait)?;
        check_positive("hand_stiffness", self.hand_stiffness)?;
        check_non_negative("hand_damping", self.hand_damping)?;
        check_non_negative("hand_integral", self.hand_integral)?;
        Ok(())
    }

    /// The press force at `s` seconds into the press (in `C`); `None` after the last key.
    pub fn press_force(&self, s: f64) -> Option<Vector3<f64>> {
        let last = self.press.last()?;
        if s > last.t {
            return None;
        }
        let i = self.press.iter().position(|k| k.t >= s).unwrap_or(0);
        if i == 0 {
            return Some(Vector3::from(self.press[0].force));
        }
        let (a, b) = (&self.press[i - 1], &self.press[i]);
        let w = (s - a.t) / (b.t - a.t);
        Some(Vector3::from(a.force) * (1.0 - w) + Vector3::from(b.force) * w)
    }
}

/// What the operator is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Phase {
    /// Flying the tip to the goal.
    Approach,
    /// Pressing with the force profile.
    Press,
    /// Pulling away until the contact is lost.
    Release,
    /// Flying home.
    Return,
}

/// The master device and its operator as a reference source; see the module docs.
#[derive(Debug, Clone)]
pub struct Teleoperator {
    /// The device.
    pub device: MasterDevice,
    /// The operator's script.
    pub operator: Operator,
    /// The controller's `K_p^f` (1/s; a diagonal gain per world axis), which the operator has
    /// learnt: the handle displacement it takes for a tip speed.
    pub k_position: Vector3<f64>,
    /// The controller's `K_f^f` (N/m; per axis of `C`): the handle displacement for a force.
    pub k_force: Vector3<f64>,
    x_m: Vector3<f64>,
    v_m: Vector3<f64>,
    lean: Vector3<f64>,
    phase: Phase,
    since: f64,
    out_of_contact: f64,
    frame: Matrix3<f64>,
    approach: Option<Vector3<f64>>,
    touched_at: Vector3<f64>,
    last_t: Option<f64>,
}

impl Teleoperator {
    /// A teleoperator; `max_force` bounds the script's press forces (N).
    pub fn new(
        device: MasterDevice,
        operator: Operator,
        k_position: Vector3<f64>,
        k_force: Vector3<f64>,
        max_force: f64,
    ) -> Result<Self, ParamError> {
        device.validate().map_err(|e| e.within("device"))?;
        operator.validate(max_force).map_err(|e| e.within("operator"))?;
        check_vec3("k_position", &k_position, true)?;
        check_vec3("k_force", &k_force, true)?;
        Ok(Self {
            device,
            operator,
            k_position,
            k_force,
            x_m: Vector3::zeros(),
            v_m: Vector3::zeros(),
            lean: Vector3::zeros(),
            phase: Phase::Approach,
            since: 0.0,
            out_of_contact: 0.0,
            frame: Matrix3::identity(),
            approach: None,
            touched_at: Vector3::zeros(),
            last_t: None,
        })
    }

    /// What the operator is doing now.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The handle's position (m).
    pub fn handle(&self) -> Vector3<f64> {
        self.x_m
    }

    /// The handle position the operator wants: a tip velocity through `K_p^f`, or a force in
    /// `C` through `K_f^f` (inverting the controller's maps, as a trained operator does).
    fn wanted(&mut self, t: f64, tip: &Vector3<f64>, y: &ContactMeasurement) -> Vector3<f64> {
        if y.in_contact {
            self.frame = y.frame;
        }
        let op = &self.operator;
        // The phase changes: contact felt, press over, contact lost for long enough.
        if self.phase == Phase::Approach && y.in_contact && y.force_c.z > op.feel {
            self.phase = Phase::Press;
            self.since = t;
            self.touched_at = y.point_w;
        }
        let pushed_far = op.release_travel.is_some_and(|d| (y.point_w - self.touched_at).norm() >= d);
        let profile_over = op.press_force(t - self.since).is_none() && op.release_travel.is_none();
        if self.phase == Phase::Press && (profile_over || pushed_far) {
            self.phase = Phase::Release;
            self.since = t;
            self.out_of_contact = t;
        }
        if self.phase == Phase::Release {
            if y.in_contact {
                self.out_of_contact = t;
            } else if t - self.out_of_contact >= op.release_wait {
                self.phase = Phase::Return;
                self.since = t;
            }
        }
        // On the way in, aim past the goal along the approach (fixed at the first update).
        let dir = *self
            .approach
            .get_or_insert_with(|| (Vector3::from(op.goal) - tip).try_normalize(1e-9).unwrap_or_default());
        let aim_in = Vector3::from(op.goal) + dir * op.approach_past;
        let fly_to = |goal: Vector3<f64>| {
            let v = (goal - tip) * op.approach_gain;
            let v = if v.norm() > op.speed { v * (op.speed / v.norm()) } else { v };
            v.component_div(&self.k_position)
        };
        let force = |f: Vector3<f64>| self.frame * f.component_div(&self.k_force);
        match self.phase {
            Phase::Approach => fly_to(aim_in),
            Phase::Press => {
                let last = op.press.last().map_or(Vector3::zeros(), |k| Vector3::from(k.force));
                force(op.press_force(t - self.since).unwrap_or(last))
            }
            Phase::Release => force(Vector3::new(0.0, 0.0, op.release_force)),
            Phase::Return => fly_to(Vector3::from(op.home)),
        }
    }
}

impl ReferenceSource<ContactTool> for Teleoperator {
    type Output = MasterCommand;

    fn reference(&mut self, c: &ReferenceContext<'_, ContactTool>, _rng: &mut SimRng) -> MasterCommand {
        let dt = self.last_t.map_or(0.0, |t0| (c.t - t0).max(0.0));
        self.last_t = Some(c.t);
        let y = c.plant.signal(c.t, c.x);
        let body = c.plant.vehicle(c.x);
        let (tip, _) = c.plant.tool_point(&body);
        let want = self.wanted(c.t, &tip, &y);
        let d = self.device;
        let op = &self.operator;
        // The haptic feedback (eq. 15): the reaction of the force on the object in contact,
        // the vehicle's velocity in free flight (the operator's u is the contact they feel).
        let f_w = y.frame * y.force_c;
        let fb_flight = if y.in_contact { Vector3::zeros() } else { body.v_w * d.k_velocity_fb };
        // The device (eq. 4) under the hand, in sub-steps of at most 1 ms.
        let n = (dt / 1e-3).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            let e = want - self.x_m;
            self.lean += e * (op.hand_integral * h);
            let f_h = (e + self.lean) * op.hand_stiffness - self.v_m * op.hand_damping;
            let f_c = self.x_m * d.k_hp + self.v_m * d.k_hd + f_w * d.k_force_fb + fb_flight;
            let a = (f_h - f_c - self.v_m * d.k_d - self.x_m * d.k_p) / d.mass;
            self.v_m += a * h;
            self.x_m += self.v_m * h;
            let r = self.x_m.norm();
            if r > d.workspace {
                self.x_m *= d.workspace / r;
                let out = self.x_m / d.workspace;
                self.v_m -= out * self.v_m.dot(&out).max(0.0);
            }
        }
        let goal = match self.phase {
            Phase::Return => op.home,
            _ => op.goal,
        };
        // The vehicle's place when the tip is at the goal (what the log shows as the reference).
        let arm = body.q_wb * c.plant.params().tool.d;
        MasterCommand { x_m: self.x_m, yaw: op.yaw, goal_w: Some(Vector3::from(goal) - arm) }
    }

    fn reset(&mut self) {
        self.x_m = Vector3::zeros();
        self.v_m = Vector3::zeros();
        self.lean = Vector3::zeros();
        self.phase = Phase::Approach;
        self.since = 0.0;
        self.out_of_contact = 0.0;
        self.frame = Matrix3::identity();
        self.approach = None;
        self.touched_at = Vector3::zeros();
        self.last_t = None;
    }
}

/// The contact probe; see the module docs.
#[derive(Debug, Clone)]
pub struct ContactProbe {
    /// The controller's friction model, against which commands are checked.
    pub friction: FrictionLimits,
    /// Bounces are counted over this long after the first touchdown (s).
    pub docking_window: f64,
    /// The undocking error is scored over this long after the release (s).
    pub undock_window: f64,
    force_errs: Vec<(f64, f64)>,
    observer_errs: Vec<f64>,
    free_err_max: f64,
    touchdowns: Vec<f64>,
    violations: u64,
    slip: f64,
    slip_now: f64,
    losses: u64,
    u_prev: bool,
    touching_prev: bool,
    release_t: Option<f64>,
    undock_max: f64,
    cart: f64,
    contact_time: f64,
    last_tick: Option<f64>,
    vehicle: Vector3<f64>,
    ch: Option<ChannelId>,
    last_scene: f64,
}

impl ContactProbe {
    /// A probe checking commands against `friction`.
    pub fn new(friction: FrictionLimits) -> Self {
        Self {
            friction,
            docking_window: 2.0,
            undock_window: 3.0,
            force_errs: Vec::new(),
            observer_errs: Vec::new(),
            free_err_max: 0.0,
            touchdowns: Vec::new(),
            violations: 0,
            slip: 0.0,
            slip_now: 0.0,
            losses: 0,
            u_prev: false,
            touching_prev: false,
            release_t: None,
            undock_max: 0.0,
            cart: 0.0,
            contact_time: 0.0,
            last_tick: None,
            vehicle: Vector3::repeat(f64::NAN),
            ch: None,
            last_scene: f64::NEG_INFINITY,
        }
    }

    /// The vehicle's position at the last step (m).
    pub fn vehicle_position(&self) -> Vector3<f64> {
        self.vehicle
    }

    /// The force-error norms `(t, |f − f_d|)` recorded in contact (N), one per control update.
    pub fn force_errors(&self) -> &[(f64, f64)] {
        &self.force_errs
    }
}

fn diag(d: &hitch_core::Diagnostics, name: &str) -> Option<f64> {
    d.values.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
}

impl<R, D> Probe<ContactTool, R, D> for ContactProbe {
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        let props: Vec<(&str, &str)> = [
            "t",
            "in_contact",
            "u",
            "f_o",
            "f_t",
            "f_n",
            "fd_o",
            "fd_t",
            "fd_n",
            "fd_raw_o",
            "fd_raw_t",
            "fd_raw_n",
            "tau_n",
            "tip_x",
            "tip_y",
            "tip_z",
            "slip_m",
            "cart_m",
        ]
        .iter()
        .map(|n| (*n, NUM))
        .collect();
        self.ch = Some(log.channel("/contact", "hitch.Contact", &props)?);
        Ok(())
    }

    fn step(
        &mut self,
        c: &ProbeContext<'_, ContactTool, R, D>,
        log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        let x = c.x;
        let w = c.plant.tool_wrench(x);
        let touching = x.contact.is_some() && w.touching;
        self.cart = x.cart.x;
        self.vehicle = x.vehicle.body.p_w;
        if let Some(ct) = &x.contact {
            self.slip_now = ct.slip_distance;
        } else if self.slip_now > 0.0 {
            self.slip += self.slip_now;
            self.slip_now = 0.0;
        }
        if touching && !self.touching_prev {
            self.touchdowns.push(c.t);
        }
        let d = c.diagnostics;
        let u = diag(d, "contact_u").is_some_and(|v| v > 0.5);
        if self.touching_prev && !touching && u {
            self.losses += 1;
        }
        self.touching_prev = touching;
        if !c.control_tick {
            return Ok(());
        }
        let fd = Vector3::new(
            diag(d, "force_cmd_o_N").unwrap_or(0.0),
            diag(d, "force_cmd_t_N").unwrap_or(0.0),
            diag(d, "force_cmd_n_N").unwrap_or(0.0),
        );
        let fd_raw = Vector3::new(
            diag(d, "force_cmd_raw_o_N").unwrap_or(0.0),
            diag(d, "force_cmd_raw_t_N").unwrap_or(0.0),
            diag(d, "force_cmd_raw_n_N").unwrap_or(0.0),
        );
        let p_d = Vector3::new(
            diag(d, "p_d_x_m").unwrap_or(f64::NAN),
            diag(d, "p_d_y_m").unwrap_or(f64::NAN),
            diag(d, "p_d_z_m").unwrap_or(f64::NAN),
        );
        let body = c.plant.vehicle(x);
        let pos_err = (body.p_w - p_d).norm();
        let since_tick = self.last_tick.map_or(0.0, |t0| c.t - t0);
        self.last_tick = Some(c.t);
        if touching && let Some(ox) = diag(d, "observed_force_x_N") {
            let observed = Vector3::new(
                ox,
                diag(d, "observed_force_y_N").unwrap_or(0.0),
                diag(d, "observed_force_z_N").unwrap_or(0.0),
            );
            self.observer_errs.push((observed - w.frame * w.force_c).norm());
        }
        if u {
            if touching {
                self.force_errs.push((c.t, (w.force_c - fd).norm()));
                self.contact_time += since_tick;
            }
            // Against the torque the controller reserved for (its sensor's), as eq. (10) uses it.
            let tau = Vector3::new(
                diag(d, "torque_o_Nm").unwrap_or(0.0),
                diag(d, "torque_t_Nm").unwrap_or(0.0),
                diag(d, "torque_n_Nm").unwrap_or(0.0),
            );
            if !self.friction.holds(&fd, &tau, 1e-9) {
                self.violations += 1;
            }
        } else if pos_err.is_finite() {
            self.free_err_max = self.free_err_max.max(pos_err);
        }
        if self.u_prev && !u {
            self.release_t = Some(c.t);
        }
        self.u_prev = u;
        if let Some(t0) = self.release_t
            && c.t - t0 <= self.undock_window
            && pos_err.is_finite()
        {
            self.undock_max = self.undock_max.max(pos_err);
        }
        let Some(l) = log else { return Ok(()) };
        if let Some(ch) = self.ch {
            let b = |v: bool| if v { 1.0 } else { 0.0 };
            l.write(
                ch,
                c.t,
                &serde_json::json!({
                    "t": c.t, "in_contact": b(touching), "u": b(u),
                    "f_o": w.force_c.x, "f_t": w.force_c.y, "f_n": w.force_c.z,
                    "fd_o": fd.x, "fd_t": fd.y, "fd_n": fd.z,
                    "fd_raw_o": fd_raw.x, "fd_raw_t": fd_raw.y, "fd_raw_n": fd_raw.z,
                    "tau_n": w.torque_c.z, "tip_x": w.point_w.x, "tip_y": w.point_w.y, "tip_z": w.point_w.z,
                    "slip_m": self.slip + self.slip_now, "cart_m": x.cart.x,
                }),
            )?;
        }
        if c.t - self.last_scene >= crate::log::SCENE_PERIOD - 1e-9 {
            self.last_scene = c.t;
            l.scene(c.t, scene(c.t, c.plant, x, &w, &self.friction))?;
        }
        Ok(())
    }

    fn finish(&mut self, _t_end: f64, m: &mut Metrics) {
        let n = self.force_errs.len() as f64;
        let mean = if n > 0.0 { self.force_errs.iter().map(|e| e.1).sum::<f64>() / n } else { f64::NAN };
        m.insert("mean_abs_force_err_n", mean);
        m.insert("max_abs_force_err_n", self.force_errs.iter().map(|e| e.1).fold(f64::NAN, f64::max));
        m.insert("contact_time_s", self.contact_time);
        m.insert("max_free_flight_pos_err_m", self.free_err_max);
        let first = self.touchdowns.first().copied().unwrap_or(f64::NAN);
        let in_window = self.touchdowns.iter().filter(|t| **t - first <= self.docking_window).count();
        m.insert("contact_bounces", in_window.saturating_sub(1) as f64);
        m.insert("touchdowns", self.touchdowns.len() as f64);
        m.insert("cone_violations", self.violations as f64);
        m.insert("slip_distance_m", self.slip + self.slip_now);
        m.insert("cart_displacement_m", self.cart);
        m.insert("contact_losses", self.losses as f64);
        if !self.observer_errs.is_empty() {
            let n = self.observer_errs.len() as f64;
            m.insert(
                "rms_observer_err_n",
                (self.observer_errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            );
        }
        m.insert("peak_undock_pos_err_m", if self.release_t.is_some() { self.undock_max } else { f64::NAN });
    }
}

/// The tool, surfaces, cart, contact force and friction cone as scene entities.
fn scene(
    t: f64,
    plant: &ContactTool,
    x: &hitch_dynamics::contact_tool::ContactToolState,
    w: &hitch_dynamics::contact_tool::ToolWrench,
    friction: &FrictionLimits,
) -> Vec<Entity> {
    let body = plant.vehicle(x);
    let (tip, _) = plant.tool_point(&body);
    let p = plant.params();
    let mut out = Vec::new();
    let disk = if x.contact.is_some() { w.point_w } else { tip };
    out.push(Entity::new("tool", t).line(&[body.p_w, tip], 0.012, Color::TAUT).sphere(
        &disk,
        2.0 * p.tool.friction.disk_radius,
        Color::LOAD,
    ));
    for (i, s) in p.surfaces.iter().enumerate() {
        let pose = plant.surface_pose(i, x.cart.x);
        out.push(Entity::new(format!("surface_{i}"), t).cube(
            &pose.translation.vector,
            &pose.rotation,
            &(s.half_extents * 2.0),
            Color::SURFACE,
        ));
    }
    if let Some(cart) = &p.cart
        && let Some(i) = p.surfaces.iter().position(|s| s.on_cart)
    {
        let pose = plant.surface_pose(i, x.cart.x);
        let axis = cart.axis.normalize();
        let base = Vector3::new(pose.translation.vector.x, pose.translation.vector.y, 0.1) + axis * 0.2;
        let yaw = axis.y.atan2(axis.x);
        out.push(Entity::new("cart", t).cube(
            &base,
            &UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            &Vector3::new(0.4, 0.3, 0.2),
            Color(0.3, 0.4, 0.8, 0.8),
        ));
    }
    let mut contact = Entity::new("contact_force", t);
    let mut cone = Entity::new("friction_cone", t);
    if w.touching {
        // The force on the object (0.1 m per newton) and the cone it must stay in.
        let f_w = w.frame * w.force_c;
        contact = contact.arrow(&w.point_w, &(f_w * 0.1), 0.015, Color::FORCE);
        let (o, tt, n) =
            (w.frame.column(0).into_owned(), w.frame.column(1).into_owned(), w.frame.column(2).into_owned());
        let h = 0.12;
        let r = h * friction.mu_s;
        let ring: Vec<Vector3<f64>> = (0..=16)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 16.0;
                w.point_w + n * h + (o * a.cos() + tt * a.sin()) * r
            })
            .collect();
        cone = cone.line(&ring, 0.004, Color(0.1, 0.7, 0.2, 0.8));
        for k in 0..4 {
            cone = cone.line(&[w.point_w, ring[k * 4]], 0.004, Color(0.1, 0.7, 0.2, 0.8));
        }
    }
    out.push(contact);
    out.push(cone);
    out
}
