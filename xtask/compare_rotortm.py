"""RotorTM's side of hitch's cooperative-transport cross-check.

RotorTM (Li, Liu, Loianno, IEEE T-RO 2023; github.com/arplaboratory/RotorTM, Python/ROS) is the
reference simulator for several multirotors carrying one payload on cables. It is not a Python
package and its simulator class starts a ROS node, so this script loads its files directly from
a checkout, with the ROS modules they import replaced by empty stand-ins, and calls its
equation-of-motion and impulse methods on an object built without the ROS constructor. hitch's
test `tests/tests/rotortm_crosscheck.rs` evaluates hitch's plant on the same numbers; the JSON
is committed, so the check runs without Python or RotorTM. Re-run after changing the cases:

    git clone https://github.com/arplaboratory/RotorTM /tmp/rotortm   # commit 069bddf checked
    python3 -m venv /tmp/rtm && /tmp/rtm/bin/pip install "numpy<2" "scipy<1.14"
    /tmp/rtm/bin/python xtask/compare_rotortm.py /tmp/rotortm tests/fixtures/rotortm_crosscheck.json

(RotorTM was written for the NumPy of ROS Noetic: its impulse writes (1,)-shaped arrays into
matrix entries, which NumPy 2 refuses; NumPy 1.26.4 was used for the committed file.)

What is read from RotorTM (its frame is z-up, quaternions [w, x, y, z] body to world, body
rates, the cable direction xi from the vehicle to the attachment point, as hitch's):

- dynamics: `simulation_base.hybrid_cooperative_rigidbody_pl_transportationEOM(t, s)` for the
  three snapdragonfly vehicles on the triangular payload (its `3_robots_triangular_payload_1m`
  case), each vehicle under a force F along its body z and a moment M, cables all taut or some
  slack. RotorTM keeps the payload's acceleration from the previous call in `self.pl_accel` and
  uses it for the cables' tensions, so its vehicles' accelerations are those of the state before;
  the script calls it twice on the same state and records both (the second is the one the model
  means; the first is what a solver stage gets after a change of state).
- impulse: `rigidbody_quad_inelastic_cable_collision(x, collision_idx)` on states where some
  cables tighten: with every other cable slack, and with one other cable already taut (which
  RotorTM's impulse leaves out).
- controller: `controller.cooperative_suspended_payload_controller(ql, qd, pl_params,
  qd_params, uav_id)` for each vehicle, with the triangular payload's and the snapdragonfly's
  gains, on payload and cable states near hover and references off it: the payload's force and
  moment, every cable's force, each vehicle's thrust and moment. `controller.py` at 069bddf holds
  an unresolved merge conflict in that method's return (two `return` lines between conflict
  markers, so the file does not import); the script keeps the second branch, which returns the
  payload's force and moment as well. Its inputs are built as `controller_node.py` builds them,
  with `xidot` the relative velocity divided by the cable length (the node's per-vehicle
  callback leaves the division commented out, which changes nothing on these 1 m cables).
"""

import json
import sys
import types
from pathlib import Path

import numpy as np

G = 9.81  # RotorTM's gravity (read_params.py)


def stub_ros():
    """Empty stand-ins for the ROS modules RotorTM's simulator imports."""

    class Anything:
        def __init__(self, *a, **k):
            pass

        def __getattr__(self, name):
            return Anything()

    names = {
        "rospy": [],
        "visualization_msgs": [],
        "visualization_msgs.msg": ["MarkerArray", "Marker"],
        "nav_msgs": [],
        "nav_msgs.msg": ["Odometry", "Path"],
        "geometry_msgs": [],
        "geometry_msgs.msg": ["PoseStamped", "Wrench", "Point"],
        "sensor_msgs": [],
        "sensor_msgs.msg": ["Imu"],
        "rotor_tm_msgs": [],
        "rotor_tm_msgs.msg": ["RPMCommand", "FMCommand"],
        "quadrotor_msgs": [],
        "quadrotor_msgs.msg": ["ukf_measurement_update"],
    }
    for mod, attrs in names.items():
        m = types.ModuleType(mod)
        for a in attrs:
            setattr(m, a, Anything)
        sys.modules[mod] = m


def load(root):
    stub_ros()
    sys.path.insert(0, str(root / "rotor_tm_utils" / "src"))
    sys.path.insert(0, str(root / "rotor_tm_sim" / "src"))
    from rotor_tm_sim import simulation_base as sb
    from rotor_tm_utils import utilslib

    return sb, utilslib


class Obj:
    pass


def triangle(utilslib):
    """RotorTM's 3_robots_triangular_payload_1m: its payload, attachment points and vehicles."""
    pl = Obj()
    pl.mass = 0.278
    pl.I = np.diag([0.00625019392, 0.00625019392, 0.01245978846])
    pl.invI = np.linalg.inv(pl.I)
    pl.grav = G
    pl.nquad = 3
    pl.rho_vec_list = np.array([[-0.1540, -0.267, 0.01125], [0.3083, 0.0, 0.01125], [-0.1540, 0.267, 0.01125]]).T
    pl.cable_length = np.array([1.0, 1.0, 1.0])
    pl.rho_vec_asym_mat = np.hstack([utilslib.vec2asym(pl.rho_vec_list[:, k]) for k in range(3)])
    P = np.vstack((np.hstack([np.eye(3)] * 3), pl.rho_vec_asym_mat))
    pl.P = P
    pl.pseudo_inv_P = np.linalg.pinv(P)
    uavs = []
    for _ in range(3):
        u = Obj()
        u.mass = 0.25
        u.I = np.diag([0.000601, 0.000589, 0.001076])
        u.invI = np.linalg.inv(u.I)
        u.grav = G
        uavs.append(u)
    return pl, uavs


class Wrench:
    def __init__(self):
        self.force = Obj()
        self.torque = Obj()


def simulator(sb, pl, uavs):
    sim = sb.simulation_base.__new__(sb.simulation_base)
    sim.pl_params = pl
    sim.uav_params = uavs
    sim.nquad = pl.nquad
    sim.pl_dim_num = 13
    sim.uav_dim_num = 13
    sim.rho_vec_list = pl.rho_vec_list
    sim.cable_len_list = np.array(pl.cable_length)
    sim.ext_force = np.zeros(3)
    sim.ext_torque = np.zeros(3)
    sim.wrench_value = Wrench()
    sim.sim_start = False
    return sim


def quat_wxyz(axis_angle):
    a = np.linalg.norm(axis_angle)
    if a < 1e-15:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate(([np.cos(a / 2)], np.sin(a / 2) * axis_angle / a))


def random_state(rng, utilslib, pl, slack):
    """A payload pose and twist, cable directions and rates (taut) or free vehicles (slack)."""
    x = np.zeros(13 + 13 * pl.nquad)
    x[0:3] = rng.uniform(-1, 1, 3)
    x[3:6] = rng.uniform(-1, 1, 3)
    x[6:10] = quat_wxyz(rng.uniform(-0.4, 0.4, 3))
    x[10:13] = rng.uniform(-1.5, 1.5, 3)
    rot = utilslib.QuatToRot(x[6:10])
    omg = x[10:13]
    xis, ws = [], []
    for i in range(pl.nquad):
        rho = pl.rho_vec_list[:, i]
        a = x[0:3] + rot @ rho
        a_dot = x[3:6] + rot @ np.cross(omg, rho)
        l = pl.cable_length[i]
        xi = np.array([0.0, 0.0, -1.0]) + rng.uniform(-0.4, 0.4, 3)
        xi /= np.linalg.norm(xi)
        w = rng.uniform(-1.5, 1.5, 3)
        w -= xi * xi.dot(w)
        if slack[i]:
            pos = a - xi * (0.8 * l)
            vel = rng.uniform(-1, 1, 3)
        else:
            pos = a - xi * l
            vel = a_dot - l * np.cross(w, xi)
        b = 13 * (i + 1)
        x[b : b + 3] = pos
        x[b + 3 : b + 6] = vel
        x[b + 6 : b + 10] = quat_wxyz(rng.uniform(-0.3, 0.3, 3))
        x[b + 10 : b + 13] = rng.uniform(-1, 1, 3)
        xis.append(xi)
        ws.append(w)
    return x


def dynamics_cases(sb, utilslib, rng):
    pl, uavs = triangle(utilslib)
    out = []
    for slack in [[0, 0, 0]] * 4 + [[0, 1, 0], [1, 0, 1], [1, 1, 1]]:
        x = random_state(rng, utilslib, pl, slack)
        F = 0.25 * G * (1.5 + 0.5 * rng.uniform(-1, 1, 3))
        M = rng.uniform(-0.01, 0.01, (3, 3))
        ext_f = np.zeros(3)
        ext_t = np.zeros(3)
        sim = simulator(sb, pl, uavs)
        sim.uav_F = F.copy()
        sim.uav_M = M.copy()
        sim.cable_is_slack = np.array(slack, dtype=float)
        first = sim.hybrid_cooperative_rigidbody_pl_transportationEOM(0.0, x.copy())
        second = sim.hybrid_cooperative_rigidbody_pl_transportationEOM(0.0, x.copy())
        out.append(
            {
                "state": x.tolist(),
                "slack": slack,
                "thrust": F.tolist(),
                "moment": M.T.tolist(),
                "ext_force": ext_f.tolist(),
                "ext_torque": ext_t.tolist(),
                "sdot_first_call": first.tolist(),
                "sdot": second.tolist(),
            }
        )
    return out


def impulse_cases(sb, utilslib, rng):
    pl, uavs = triangle(utilslib)
    out = []
    # (collide, taut before): the colliding cables at their length, stretching; the others
    # slack within reach, or taut.
    for collide, taut in [([1, 0, 0], []), ([1, 1, 0], []), ([1, 1, 1], []), ([0, 1, 0], [0, 2])]:
        slack = [0 if (c or i in taut) else 1 for i, c in enumerate(collide)]
        x = random_state(rng, utilslib, pl, slack)
        rot = utilslib.QuatToRot(x[6:10])
        for i in range(3):
            if collide[i]:
                rho = pl.rho_vec_list[:, i]
                a = x[0:3] + rot @ rho
                a_dot = x[3:6] + rot @ np.cross(x[10:13], rho)
                b = 13 * (i + 1)
                xi = (a - x[b : b + 3]) / np.linalg.norm(a - x[b : b + 3])
                tangential = rng.uniform(-0.3, 0.3, 3)
                tangential -= xi * xi.dot(tangential)
                x[b + 3 : b + 6] = a_dot - 0.8 * xi + tangential
        sim = simulator(sb, pl, uavs)
        after = sim.rigidbody_quad_inelastic_cable_collision(x.copy(), np.array(collide, dtype=float))
        out.append({"state": x.tolist(), "collide": collide, "taut_before": taut, "after": np.asarray(after).tolist()})
    return out


def load_controller(root, utilslib):
    text = (root / "rotor_tm_control" / "src" / "rotor_tm_control" / "controller.py").read_text()
    lines, keep, out = text.splitlines(), True, []
    for line in lines:
        if line.startswith("<<<<<<<"):
            keep = False
            continue
        if line.startswith("======="):
            keep = True
            continue
        if line.startswith(">>>>>>>"):
            continue
        if keep:
            out.append(line)
    sys.path.insert(0, str(root / "rotor_tm_control" / "src"))
    mod = types.ModuleType("rotor_tm_controller_resolved")
    exec(compile("\n".join(out), "controller.py", "exec"), mod.__dict__)
    return mod.controller


def controller_cases(root, utilslib, rng):
    ctrl_cls = load_controller(root, utilslib)
    pl, uavs = triangle(utilslib)
    pl.sim_start = False
    pl.Kp = np.diag([3.08, 3.08, 6.25])
    pl.Kd = np.diag([2.15, 2.15, 3.42])
    pl.Kpe = np.diag([0.55, 0.50, 0.16])
    pl.Kde = np.diag([0.162, 0.162, 0.068])
    for u in uavs:
        u.l = 1.0
        u.Kxi = np.diag([16.0, 16.0, 16.0])
        u.Kw = np.diag([6.7, 6.7, 3.1])
        u.Kpe = np.diag([0.25, 0.25, 0.08])
        u.Kde = np.diag([0.025, 0.025, 0.005])
    col = lambda v: np.asarray(v, dtype=float).reshape((3, 1))
    out = []
    for k in range(6):
        x = random_state(rng, utilslib, pl, [0, 0, 0])
        if k == 0:
            # Hanging still under vertical cables at the reference.
            x[3:] = 0.0
            x[6:10] = [1.0, 0.0, 0.0, 0.0]
            for i in range(3):
                b = 13 * (i + 1)
                x[b : b + 3] = x[0:3] + pl.rho_vec_list[:, i] + np.array([0.0, 0.0, 1.0])
                x[b + 6 : b + 10] = [1.0, 0.0, 0.0, 0.0]
        ref = {
            "pos_des": x[0:3] + (0.0 if k == 0 else 1.0) * rng.uniform(-0.3, 0.3, 3),
            "vel_des": (0.0 if k == 0 else 1.0) * rng.uniform(-0.5, 0.5, 3),
            "acc_des": (0.0 if k == 0 else 1.0) * rng.uniform(-0.5, 0.5, 3),
        }
        rot = utilslib.QuatToRot(x[6:10])
        ql = {
            "pos": col(x[0:3]),
            "vel": col(x[3:6]),
            "quat": x[6:10].reshape((4, 1)),
            "omega": col(x[10:13]),
            "rot": rot,
            "pos_des": col(ref["pos_des"]),
            "vel_des": col(ref["vel_des"]),
            "acc_des": col(ref["acc_des"]),
            "jrk_des": col(np.zeros(3)),
            "quat_des": np.array([[1.0], [0.0], [0.0], [0.0]]),
            "omega_des": col(np.zeros(3)),
            "yaw_des": 0.0,
            "yawdot_des": 0.0,
        }
        qd = []
        for i in range(3):
            b = 13 * (i + 1)
            rho = pl.rho_vec_list[:, i]
            a = x[0:3] + rot @ rho
            a_dot = x[3:6] + rot @ np.cross(x[10:13], rho)
            xi = (a - x[b : b + 3]) / np.linalg.norm(a - x[b : b + 3])
            xidot = (a_dot - x[b + 3 : b + 6]) / pl.cable_length[i]
            qd.append(
                {
                    "pos": col(x[b : b + 3]),
                    "vel": col(x[b + 3 : b + 6]),
                    "quat": x[b + 6 : b + 10].reshape((4, 1)),
                    "omega": col(x[b + 10 : b + 13]),
                    "rot": utilslib.QuatToRot(x[b + 6 : b + 10]),
                    "xi": col(xi),
                    "xixiT": col(xi) @ col(xi).T,
                    "xidot": col(xidot),
                    "yaw_des": 0.0,
                    "yawdot_des": 0.0,
                }
            )
        thrust, moment, mu, pl_f, pl_m = [], [], None, None, None
        for i in range(3):
            c = ctrl_cls()
            res = c.cooperative_suspended_payload_controller(ql, qd, pl, uavs, i)
            mu, _, qd_F, qd_M, _, _, pl_f, pl_m = res
            thrust.append(float(np.asarray(qd_F[i]).reshape(-1)[0]))
            moment.append(np.asarray(qd_M[i]).reshape(-1).tolist())
        out.append(
            {
                "state": x.tolist(),
                "reference": {k2: np.asarray(v).tolist() for k2, v in ref.items()},
                "payload_force": np.asarray(pl_f).reshape(-1).tolist(),
                "payload_moment": np.asarray(pl_m).reshape(-1).tolist(),
                "mu": np.asarray(mu).reshape(-1).tolist(),
                "thrust": thrust,
                "moment": moment,
            }
        )
    return out


def main():
    root, dest = Path(sys.argv[1]), sys.argv[2]
    sb, utilslib = load(root)
    rng = np.random.default_rng(20261225)
    commit = ""
    head = root / ".git" / "HEAD"
    if head.exists():
        import subprocess

        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    data = {
        "rotortm_commit": commit,
        "numpy_version": np.__version__,
        "gravity": G,
        "dynamics": dynamics_cases(sb, utilslib, rng),
        "impulse": impulse_cases(sb, utilslib, rng),
        "controller": controller_cases(root, utilslib, rng),
    }
    Path(dest).write_text(json.dumps(data, indent=1) + "\n")
    n = {k: len(data[k]) for k in ("dynamics", "impulse", "controller")}
    print(f"wrote {dest}: {n}")


if __name__ == "__main__":
    main()
