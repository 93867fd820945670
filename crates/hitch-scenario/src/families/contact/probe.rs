//! The contact probe: its metrics, `/contact` and the scene; see the parent module.
//!
//! **Phases of a contact.** The force error is scored per phase of each contact (from the
//! controller's contact function switching on, eq. 7, to it switching off): the *docking*
//! transient (its first [`ContactProbe::settle`] seconds), the *press* (from then to the
//! operator's release command: [`ContactProbe::release_lead`] before the first control update
//! whose raw normal command is a pull, `f*_n < 0`, the handle's travel to the pull) and the
//! *release* tail (from the command to the contact function switching off). `mean_abs_force_err_n` and `max_abs_force_err_n` are the press's: the tracking of the
//! operator's force while they press, which is what Mohammadi et al. 2021 (Sec. 5.2.1) report;
//! the docking transient and the release are reported beside it (`docking_*`, `release_*`,
//! `release_time_s`), and `contact_*` over the whole of every contact.

use hitch_core::Plant;
use hitch_core::contact::FrictionLimits;
use hitch_dynamics::contact_tool::ContactTool;
use hitch_sim::SimError;
use hitch_sim::log::scene::{Color, Entity};
use hitch_sim::log::schema::NUM;
use hitch_sim::metrics::Metrics;
use hitch_sim::probe::{ChannelId, Probe, ProbeContext, ProbeLog};
use nalgebra::{UnitQuaternion, Vector3};

/// The contact probe; see the module docs.
#[derive(Debug, Clone)]
pub struct ContactProbe {
    /// The controller's friction model, against which commands are checked.
    pub friction: FrictionLimits,
    /// Bounces are counted over this long after the first touchdown (s).
    pub docking_window: f64,
    /// The undocking error is scored over this long after the release (s).
    pub undock_window: f64,
    /// The docking transient scored apart from the press: this long after the contact
    /// function switches on (s).
    pub settle: f64,
    /// The release command begins this long before the raw normal command turns negative: the
    /// handle's travel from the press to the pull (60 ms with the default device and hand).
    pub release_lead: f64,
    force_errs: Vec<(f64, f64)>,
    /// The force errors by phase (docking, press, release) and the press's normal forces (N).
    phase_errs: [Vec<f64>; 3],
    /// The press's samples `(t, |f − f_d|, f_n, Δt)`: its last are moved to the release when
    /// the pull shows that the handle was already on its way.
    press: Vec<(f64, f64, f64, f64)>,
    /// The current contact's start and its release command's time.
    episode: Option<(f64, Option<f64>)>,
    release_time: f64,
    releases: u64,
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
            settle: 1.0,
            release_lead: 0.2,
            force_errs: Vec::new(),
            phase_errs: [Vec::new(), Vec::new(), Vec::new()],
            press: Vec::new(),
            episode: None,
            release_time: 0.0,
            releases: 0,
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

/// Mean and largest of `v` (NaN for none).
fn mean_max(v: &[f64]) -> (f64, f64) {
    let mean = if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
    (mean, v.iter().copied().fold(f64::NAN, f64::max))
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
        // A loss: the tool leaves the surface while the controller holds the contact and the
        // operator has not asked to release (after a release command, leaving is the point).
        let releasing = self.episode.is_some_and(|(_, pull)| pull.is_some());
        if self.touching_prev && !touching && u && !releasing {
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
        // The contact's phases (module docs).
        if u && !self.u_prev {
            self.episode = Some((c.t, None));
        }
        if let Some((t0, pull)) = self.episode.as_mut() {
            if !u {
                if let Some(tp) = *pull {
                    self.release_time += c.t - tp;
                    self.releases += 1;
                }
                self.episode = None;
            } else {
                if pull.is_none() && fd_raw.z < 0.0 {
                    *pull = Some(c.t);
                    // The handle's travel towards the pull was the release already.
                    while self.press.last().is_some_and(|s| s.0 > c.t - self.release_lead) {
                        let (_, e, _, _) = self.press.pop().expect("checked");
                        self.phase_errs[2].push(e);
                    }
                }
                if touching {
                    let e = (w.force_c - fd).norm();
                    if pull.is_some() {
                        self.phase_errs[2].push(e);
                    } else if c.t - *t0 < self.settle {
                        self.phase_errs[0].push(e);
                    } else {
                        self.press.push((c.t, e, w.force_c.z, since_tick));
                    }
                }
            }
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
            // A release command asks for no force: the cone is the press's constraint.
            if fd_raw.z >= 0.0 && !self.friction.holds(&fd, &tau, 1e-9) {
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
        if c.t - self.last_scene >= hitch_sim::log::SCENE_PERIOD - 1e-9 {
            self.last_scene = c.t;
            l.scene(c.t, scene(c.t, c.plant, x, &w, &self.friction))?;
        }
        Ok(())
    }

    fn finish(&mut self, _t_end: f64, m: &mut Metrics) {
        let all: Vec<f64> = self.force_errs.iter().map(|e| e.1).collect();
        self.phase_errs[1] = self.press.iter().map(|s| s.1).collect();
        for (prefix, v) in [
            ("contact_", &all),
            ("docking_", &self.phase_errs[0]),
            ("", &self.phase_errs[1]),
            ("release_", &self.phase_errs[2]),
        ] {
            let (mean, max) = mean_max(v);
            m.insert(&format!("{prefix}mean_abs_force_err_n"), mean);
            m.insert(&format!("{prefix}max_abs_force_err_n"), max);
        }
        m.insert("press_time_s", self.press.iter().map(|s| s.3).sum());
        m.insert("mean_press_force_n", mean_max(&self.press.iter().map(|s| s.2).collect::<Vec<_>>()).0);
        // From the release command to the contact function's release, averaged over releases.
        m.insert(
            "release_time_s",
            if self.releases > 0 { self.release_time / self.releases as f64 } else { f64::NAN },
        );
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
