"""udaan's side of hitch's slung-load cross-check.

udaan 1.3 (`pip install udaan`) models a quadrotor with a cable-suspended point-mass payload
(Sreenath, Lee & Kumar, CDC 2013) and ships their geometric payload controller and the system's
flatness map. This script evaluates udaan's own code on a fixed, seeded set of states, inputs and
trajectory samples and writes one JSON file; hitch's test `tests/tests/udaan_crosscheck.rs`
evaluates hitch's plant, controller and flatness map on the same numbers and states the
agreement. The JSON is committed, so the check runs without Python; re-run this script after
changing the cases (or to check a new udaan release):

    python3 xtask/compare_udaan.py tests/fixtures/udaan_crosscheck.json

What is compared (udaan's frame is z-up with the cable direction q from vehicle to load, as
hitch's):

- dynamics: the payload acceleration, the cable's angular acceleration and the vehicle's body
  angular acceleration under a thrust and torque, read from one explicit-Euler substep of
  udaan's `_zoh` with `h = 1` (the increments are then the derivatives);
- controller: udaan's `QuadCSPayloadController` thrust vector at a constant set-point (udaan
  sets the cable feedforward q_c', q_c'' to zero, which is what hitch's flatness feedforward
  gives on a constant set-point) and the scalar thrust `f = F . R e3` of its attitude
  controller;
- flatness: `Flat2State.quadrotor_payload` on an analytic load trajectory (derivatives to the
  6th order): q and its first four derivatives, the vehicle's position, velocity and
  acceleration, the thrust, and, on a trajectory in the x-z plane (where udaan's heading
  construction b1 ~ projection of e1 and hitch's ZYX yaw 0 coincide), the body rate and torque.
  With them go central differences of udaan's own q'' (to its 3rd and 4th derivatives) and of
  its own attitude (to the body rate): they are the evidence for which side is right where
  hitch and udaan differ (udaan's hand-expanded 3rd and 4th derivatives of q, and what it
  derives from them: the body rate and the torque).
"""

import json
import sys
from importlib.metadata import version

import numpy as np

try:
    from udaan.control.quadrotor.geometric_attitude import GeometricAttitudeController
    from udaan.control.quadrotor_cspayload.payload_controller import QuadCSPayloadController
    from udaan.manif import S2, SO3, TS2, TSO3
    from udaan.models.quadrotor_cspayload.base import QuadrotorCsPayloadBase
    from udaan.utils.flat2state import Flat2State
except ImportError as e:
    print(json.dumps({"error": f"udaan not importable: {e}"}))
    sys.exit(3)

MQ, ML, L = 0.9, 0.2, 1.0  # udaan's defaults (core/defaults.py)
J = np.diag([0.0023, 0.0023, 0.004])
G = 9.81


def rot_from_rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def random_state(rng):
    th, ph = rng.uniform(0, 0.8), rng.uniform(-np.pi, np.pi)
    q = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), -np.cos(th)])
    w = rng.normal(size=3)
    w -= q * q.dot(w)
    rot = rot_from_rpy(*rng.uniform(-0.4, 0.4, size=3))
    return {
        "x_l": rng.uniform(-1, 1, size=3) + np.array([0, 0, 1.0]),
        "v_l": rng.normal(size=3) * 0.5,
        "q": q,
        "w": w,
        "rot": rot,
        "w_b": rng.normal(size=3),
    }


def udaan_state(s):
    m = QuadrotorCsPayloadBase()
    m.reset(
        payload_position=s["x_l"].copy(),
        payload_velocity=s["v_l"].copy(),
        cable_attitude=S2(s["q"].copy()),
        cable_angular_velocity=TS2(s["w"].copy()),
        orientation=SO3(s["rot"].copy()),
        angular_velocity=TSO3(s["w_b"].copy()),
    )
    return m


def dynamics(rng, n):
    out = []
    for _ in range(n):
        s = random_state(rng)
        f = rng.uniform(5, 18)
        tau = rng.normal(size=3) * 0.05
        m = udaan_state(s)
        v0 = m.state.payload_velocity.copy()
        w0 = np.asarray(m.state.cable_angular_velocity).copy()
        om0 = np.asarray(m.state.angular_velocity).copy()
        m._zoh(np.float64(f), tau, 1.0)
        out.append(
            {
                **{k: np.asarray(v).tolist() for k, v in s.items()},
                "thrust": f,
                "torque": tau.tolist(),
                "a_l": (m.state.payload_velocity - v0).tolist(),
                "w_dot": (np.asarray(m.state.cable_angular_velocity) - w0).tolist(),
                "w_b_dot": (np.asarray(m.state.angular_velocity) - om0).tolist(),
            }
        )
    return out


def controller(rng, n):
    out = []
    for _ in range(n):
        s = random_state(rng)
        sd = rng.uniform(-1, 1, size=3) + np.array([0, 0, 1.0])
        c = QuadCSPayloadController()
        c.setpoint = lambda t, sd=sd: (sd, np.zeros(3), np.zeros(3))
        m = udaan_state(s)
        force = c.compute(0.0, m.state)
        att = GeometricAttitudeController(inertia=J)
        f, _ = att.compute(0.0, (m.state.orientation, m.state.angular_velocity), force)
        out.append(
            {
                **{k: np.asarray(v).tolist() for k, v in s.items()},
                "setpoint": sd.tolist(),
                "force": np.asarray(force).tolist(),
                "thrust": float(f),
            }
        )
    return out


def eight(t, planar):
    """x_L(t) = c + [a sin wt, b sin 2wt, h cos wt] (b = 0 in the x-z plane) and 6 derivatives."""
    a, b, h, w = 1.2, 0.0 if planar else 0.8, 0.3, 1.3
    c = np.array([0.0, 0.0, 1.5])
    ds = []
    for k in range(7):
        s1 = w**k * np.sin(w * t + k * np.pi / 2)
        s2 = (2 * w) ** k * np.sin(2 * w * t + k * np.pi / 2)
        c1 = w**k * np.cos(w * t + k * np.pi / 2)
        v = np.array([a * s1, b * s2, h * c1])
        ds.append(v + (c if k == 0 else 0))
    return ds


KEYS = ["x", "dx", "d2x", "d3x", "d4x", "d5x", "d6x"]


def udaan_flat(t, planar):
    ds = eight(t, planar)
    st = Flat2State.quadrotor_payload(dict(zip(KEYS, ds)), mQ=MQ, mL=ML, cable_len=L, J=J)
    qs = Flat2State.compute_q_vectors(ds[2], ds[3], ds[4], ds[5], ds[6], MQ, ML)[:5]
    return ds, st, qs


def flatness(times, planar):
    out = []
    h = 1e-4
    for t in times:
        ds, st, (q, dq, d2q, d3q, d4q) = udaan_flat(t, planar)
        # Central differences of udaan's own q'' and of its attitude (R is row-stacked there:
        # rows b1, b2, b3), to tell which derivatives are right.
        _, stm, qm = udaan_flat(t - h, planar)
        _, stp, qp = udaan_flat(t + h, planar)
        d3q_fd = (qp[2] - qm[2]) / (2 * h)
        d4q_fd = (qp[2] - 2 * d2q + qm[2]) / h**2
        r, rdot = st["R"].T, (stp["R"].T - stm["R"].T) / (2 * h)
        w_hat = r.T @ rdot
        omega_fd = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        out.append(
            {
                "t": t,
                "planar": planar,
                "x": [d.tolist() for d in ds],
                "q": [v.tolist() for v in (q, dq, d2q, d3q, d4q)],
                "d3q_fd": d3q_fd.tolist(),
                "d4q_fd": d4q_fd.tolist(),
                "omega_fd": omega_fd.tolist(),
                "x_q": st["xQ"].tolist(),
                "v_q": st["vQ"].tolist(),
                "a_q": st["aQ"].tolist(),
                "thrust": float(st["f"]),
                "omega": np.asarray(st["Omega"]).tolist(),
                "torque": np.asarray(st["M"]).tolist(),
            }
        )
    return out


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "tests/fixtures/udaan_crosscheck.json"
    rng = np.random.default_rng(20261216)
    data = {
        "udaan_version": version("udaan"),
        "numpy_version": version("numpy"),
        "params": {"quad_mass": MQ, "load_mass": ML, "cable_length": L, "inertia": np.diag(J).tolist(), "gravity": G},
        "dynamics": dynamics(rng, 20),
        "controller": controller(rng, 20),
        "flatness": flatness([0.3, 1.1, 2.7, 4.0], False) + flatness([0.5, 1.9, 3.3], True),
    }
    with open(path, "w") as f:
        json.dump(data, f, indent=1)
    print(f"wrote {path}: {len(data['dynamics'])} dynamics, {len(data['controller'])} controller, "
          f"{len(data['flatness'])} flatness samples (udaan {data['udaan_version']})")


if __name__ == "__main__":
    main()
