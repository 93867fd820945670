"""RotorPy's side of `cargo xtask compare rotorpy`.

Runs RotorPy's own Crazyflie case -- SE3Control with RotorPy's parameters on a 1.5 m circle
with a 6 s period about (0, 0, 1) m, started on the reference, simulator at 100 Hz, no wind,
10 s -- several times, and prints one JSON object: the best wall time of `Environment.run`,
the position-error RMS after 2 s (state against the flat reference at each simulator step),
the integration error (default RK45 tolerances against a fine integration of the same run),
and the versions used. hitch's side is `hitch run circle_crazyflie_rotorpy`, the same case.

Usage: python3 compare_rotorpy.py [repeats]
"""

import json
import sys
import time
from importlib.metadata import version

try:
    import numpy as np
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import NoWind
    from scipy.spatial.transform import Rotation
except ImportError as e:  # the Rust side turns this into install instructions
    print(json.dumps({"error": f"rotorpy not importable: {e}"}))
    sys.exit(3)

G = 9.81  # RotorPy's gravity (vehicles/multirotor.py, controllers/quadrotor_control.py)
CENTER = np.array([0.0, 0.0, 1.0])
RADIUS = 1.5
PERIOD = 6.0
T_FINAL = 10.0


def flat_attitude(traj, t):
    """Attitude (x, y, z, w) whose thrust axis carries the reference acceleration, yaw 0."""
    f = traj.update(t)
    b3 = f["x_ddot"] + np.array([0.0, 0.0, G])
    b3 /= np.linalg.norm(b3)
    c1 = np.array([1.0, 0.0, 0.0])  # yaw 0
    b2 = np.cross(b3, c1)
    b2 /= np.linalg.norm(b2)
    b1 = np.cross(b2, b3)
    return np.column_stack([b1, b2, b3])


def start_state(traj):
    """On the reference at t = 0: position, velocity, attitude and body rate, hover rotor speed."""
    f = traj.update(0.0)
    r0 = flat_attitude(traj, 0.0)
    h = 1e-6
    rdot = (flat_attitude(traj, h) - flat_attitude(traj, -h)) / (2 * h)
    w_hat = r0.T @ rdot
    w = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
    hover = np.sqrt(quad_params["mass"] * G / (4 * quad_params["k_eta"]))
    return {
        "x": f["x"],
        "v": f["x_dot"],
        "q": Rotation.from_matrix(r0).as_quat(),
        "w": w,
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover),
    }


def run_once(integrator_kwargs=None):
    traj = ThreeDCircularTraj(
        center=CENTER, radius=np.array([RADIUS, RADIUS, 0.0]), freq=np.array([1 / PERIOD, 1 / PERIOD, 0.0])
    )
    vehicle = Multirotor(quad_params, initial_state=start_state(traj), integrator_kwargs=integrator_kwargs)
    env = Environment(
        vehicle=vehicle,
        controller=SE3Control(quad_params),
        trajectory=traj,
        wind_profile=NoWind(),
        sim_rate=100,
    )
    t0 = time.perf_counter()
    res = env.run(t_final=T_FINAL, use_mocap=False, terminate=False, plot=False, animate_bool=False, verbose=False)
    wall = time.perf_counter() - t0
    t = np.asarray(res["time"])
    err = np.linalg.norm(np.asarray(res["state"]["x"]) - np.asarray(res["flat"]["x"]), axis=1)
    late = err[t >= 2.0 - 1e-9]
    return wall, float(np.sqrt(np.mean(late**2))), float(err.max()), float(t[-1]), np.asarray(res["state"]["x"])


def integration_error():
    """Largest position difference (m) between RotorPy's default integration (scipy RK45 at its
    default tolerances) and a fine one (rtol 1e-11, atol 1e-13), at the simulator's steps."""
    default = run_once()[4]
    fine = run_once({"rtol": 1e-11, "atol": 1e-13})[4]
    n = min(len(default), len(fine))
    return float(np.linalg.norm(default[:n] - fine[:n], axis=1).max())


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    runs = [run_once() for _ in range(repeats)]
    best = min(r[0] for r in runs)
    _, rms, mx, t_end, _ = runs[0]
    print(
        json.dumps(
            {
                "rotorpy_version": version("rotorpy"),
                "wall_best_s": best,
                "walls_s": [r[0] for r in runs],
                "rms_pos_err_after_2s_m": rms,
                "max_pos_err_m": mx,
                "sim_time_s": t_end,
                "integration_error_m": integration_error(),
                "gains": {
                    "kp_pos": [6.5, 6.5, 15.0],
                    "kd_pos": [4.0, 4.0, 9.0],
                    "kp_att": quad_params.get("kp_att"),
                    "kd_att": quad_params.get("kd_att"),
                },
            }
        )
    )


if __name__ == "__main__":
    main()
