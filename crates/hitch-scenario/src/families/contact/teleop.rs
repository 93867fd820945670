//! The haptic master device (the paper's eqs. 4 and 15) and the scripted operator, as a
//! reference source; see the parent module.

use hitch_core::contact::{ContactMeasurement, MasterCommand};
use hitch_core::error::{check_non_negative, check_positive, check_vec3};
use hitch_core::{ParamError, Plant, Provides};
use hitch_dynamics::contact_tool::ContactTool;
use hitch_sim::operator::{OperatorChannel, OperatorConfig, OperatorSource};
use hitch_sim::reference::{ReferenceContext, ReferenceSource};
use hitch_sim::rng::SimRng;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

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
    /// The master–slave channel's delay, each way (s): the command reaches the controller, and
    /// the force and velocity fed back reach the hand, this late (Lee and Spong's constant
    /// delay; 0, the default, as in the paper's experiments, which leave delay to future work).
    pub delay: f64,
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
            delay: 0.0,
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
        check_non_negative("delay", self.delay)?;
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
    /// Ease off once the object moves: when the contact point has travelled `ease_after`
    /// metres from where it touched, the operator holds `ease_force` (in `C`, N) instead of the
    /// profile, as a person pushing a cart lets up once it rolls.
    pub ease_after: Option<f64>,
    /// The force held after easing off (N, in `C`).
    pub ease_force: [f64; 3],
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
            ease_after: None,
            ease_force: [0.0; 3],
            release_wait: 0.5,
            hand_stiffness: 200.0,
            hand_damping: 8.0,
            hand_integral: 2.0,
        }
    }
}

impl Operator {
    /// The default operator with a paced press, hitch's reading of a person at the handle
    /// (Mohammadi et al. 2021 give the commanded force of Fig. 8c, not a script): the normal
    /// force raised by 0.1 N/s in two steps with holds (0.5 N, 1.0 N held 3 s, 1.5 N held 5 s),
    /// then 0.3 N and 0.2 N along the plate at 0.06 N/s and 0.04 N/s, held 5 s and taken back,
    /// 34 s in all at 1.3 N on average (the paper's 0.11 N being "less than 10 %" of its force
    /// puts its average above 1.1 N). The default, [`Operator::default`], ramps without a
    /// pause at 0.17–0.33 N/s, a harder profile than a person presses.
    pub fn paced() -> Self {
        let key = |t: f64, force: [f64; 3]| ForceKey { t, force };
        Self {
            press: vec![
                key(0.0, [0.0, 0.0, 0.5]),
                key(5.0, [0.0, 0.0, 1.0]),
                key(8.0, [0.0, 0.0, 1.0]),
                key(13.0, [0.0, 0.0, 1.5]),
                key(16.0, [0.0, 0.0, 1.5]),
                key(21.0, [0.3, 0.2, 1.5]),
                key(26.0, [0.3, 0.2, 1.5]),
                key(31.0, [0.0, 0.0, 1.5]),
                key(34.0, [0.0, 0.0, 1.5]),
            ],
            ..Self::default()
        }
    }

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
        if let Some(d) = self.ease_after {
            check_positive("ease_after", d)?;
            hitch_core::contact::check_force_command(
                "ease_force",
                &Vector3::from(self.ease_force),
                max_force,
            )?;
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

/// What the hand feels of the slave side at one time: the contact, the vehicle's velocity, the
/// tool's tip.
#[derive(Debug, Clone, Copy)]
struct Felt {
    y: ContactMeasurement,
    v_w: Vector3<f64>,
    tip: Vector3<f64>,
}

/// The newest entry of `q` at most `at` old (the oldest before any is), dropping older ones.
fn delayed<T: Copy>(q: &mut VecDeque<(f64, T)>, at: f64) -> T {
    while q.len() >= 2 && q[1].0 <= at + 1e-9 {
        q.pop_front();
    }
    q[0].1
}

/// The master device and its operator as a reference source; see the module docs. The
/// operator is the script ([`Operator`]) or a person ([`Teleoperator::with_operator`]: a live
/// viewer's commands, or a log's replayed).
#[derive(Debug)]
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
    eased: bool,
    last_t: Option<f64>,
    felt: VecDeque<(f64, Felt)>,
    sent: VecDeque<(f64, MasterCommand)>,
    person: Option<OperatorChannel>,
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
            eased: false,
            last_t: None,
            felt: VecDeque::new(),
            sent: VecDeque::new(),
            person: None,
        })
    }

    /// A person at the handle instead of the script: each command's velocity (m/s, world,
    /// bounded by `cfg`) is the tip velocity they ask, the handle displacement `v / K_p^f` they
    /// hold (in contact the controller reads it as a force, as it reads a hand), until the
    /// command's timeout lets the handle go back to its centre.
    pub fn with_operator(mut self, source: Box<dyn OperatorSource>, cfg: OperatorConfig) -> Self {
        self.person = Some(OperatorChannel::new(source, cfg));
        self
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
                let eased = op.ease_after.is_some_and(|d| (y.point_w - self.touched_at).norm() >= d);
                self.eased |= eased;
                if self.eased {
                    force(Vector3::from(op.ease_force))
                } else {
                    let last = op.press.last().map_or(Vector3::zeros(), |k| Vector3::from(k.force));
                    force(op.press_force(t - self.since).unwrap_or(last))
                }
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
        let body = c.plant.vehicle(c.x);
        let (tip, _) = c.plant.tool_point(&body);
        let d = self.device;
        // What the hand feels is the slave side `delay` ago.
        self.felt.push_back((c.t, Felt { y: c.plant.signal(c.t, c.x), v_w: body.v_w, tip }));
        let felt = delayed(&mut self.felt, c.t - d.delay);
        let y = felt.y;
        let want = match self.person.as_mut() {
            Some(ch) => ch.step(c.t).velocity.component_div(&self.k_position),
            None => self.wanted(c.t, &felt.tip, &y),
        };
        let op = &self.operator;
        // The haptic feedback (eq. 15): the reaction of the force on the object in contact,
        // the vehicle's velocity in free flight (the operator's u is the contact they feel).
        let f_w = y.frame * y.force_c;
        let fb_flight = if y.in_contact { Vector3::zeros() } else { felt.v_w * d.k_velocity_fb };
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
        let cmd = MasterCommand { x_m: self.x_m, yaw: op.yaw, goal_w: Some(Vector3::from(goal) - arm) };
        // The command reaches the controller `delay` later.
        self.sent.push_back((c.t, cmd));
        delayed(&mut self.sent, c.t - d.delay)
    }

    fn take_events(&mut self, out: &mut Vec<hitch_core::PlantEvent>) {
        if let Some(ch) = self.person.as_mut() {
            ch.take_events(out);
        }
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
        self.eased = false;
        self.last_t = None;
        self.felt.clear();
        self.sent.clear();
        if let Some(ch) = self.person.as_mut() {
            ch.reset();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hitch_dynamics::contact_tool::{ContactToolParams, ToolParams};
    use hitch_dynamics::{Multirotor, params};
    use hitch_sim::rng::Stream;

    fn teleop(delay: f64) -> Teleoperator {
        let device = MasterDevice { delay, ..MasterDevice::default() };
        Teleoperator::new(device, Operator::default(), Vector3::repeat(3.0), Vector3::repeat(40.0), 6.0)
            .unwrap()
    }

    /// Step `t` at 100 Hz over 3 s against the vehicle hovering at rest until 1 s, then moving
    /// at 0.3 m/s east (`moving_from`); the commands and the handle's positions.
    fn fly(mut t: Teleoperator, moving_from: f64) -> (Vec<MasterCommand>, Vec<Vector3<f64>>) {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let tool = ToolParams::mohammadi2021();
        let plant = ContactTool::new(quad, ContactToolParams { tool, surfaces: vec![], cart: None }).unwrap();
        let rest = plant.hover_state(Vector3::new(0.0, 0.0, 1.0), 0.0);
        let mut moving = rest;
        moving.vehicle.body.v_w = Vector3::new(0.3, 0.0, 0.0);
        let body = plant.vehicle(&rest);
        let mut rng = Stream::Reference.rng(1);
        let (mut cmds, mut handle) = (Vec::new(), Vec::new());
        for k in 0..300 {
            let time = f64::from(k) * 0.01;
            let x = if time >= moving_from - 1e-9 { &moving } else { &rest };
            let c = ReferenceContext { t: time, plant: &plant, x, estimate: &body };
            cmds.push(t.reference(&c, &mut rng));
            handle.push(t.handle());
        }
        (cmds, handle)
    }

    #[test]
    fn the_channel_delay_shifts_the_command_and_the_feedback_by_its_length() {
        // Delayed 0.2 s each way, with the vehicle starting to move at 1 s: the hand feels it
        // at 1.2 s, so its handle moves as an undelayed one's does with the vehicle moving
        // from 1.2 s, and the controller gets each command 0.2 s (20 updates) late.
        let (plain, plain_handle) = fly(teleop(0.0), 1.2);
        let (late, late_handle) = fly(teleop(0.2), 1.0);
        assert!(plain_handle == late_handle, "the hand feels the same, 0.2 s late");
        for k in 0..300 {
            let expect = if k >= 20 { plain[k - 20] } else { plain[0] };
            assert_eq!(late[k].x_m, expect.x_m, "update {k}");
        }
        // The vehicle's 0.3 m/s is felt (the velocity feedback moves the handle against the
        // hand) from the moment it reaches the hand, not before.
        let (_, still) = fly(teleop(0.0), 10.0);
        assert!(still[..120] == plain_handle[..120], "felt before it happened");
        let felt = (120..300).map(|k| (still[k] - plain_handle[k]).norm()).fold(0.0, f64::max);
        assert!(felt > 1e-4, "{felt}");
    }
}
