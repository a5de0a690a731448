"""Reference arrays of the four loops before the batch engine (issue 12 equivalence tests).

Run once, at the commit named in README.md, by the code that had the old loops
(``Simulator.run``, ``simulate_nominal``, ``simulate_translational``,
``simulate_ibvs``)::

    python tests/data/equivalence/make_reference.py

It writes ``reference.npz`` next to itself: for each case ``<case>/<array>`` holds
every 10th recorded sample (20 Hz) of 0.5 s, and ``cases.json`` the inputs of
each case. The new loop must reproduce them to 1e-9 relative.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CONTROLLERS = ("geometric", "ioabsc", "absc", "absc-modified", "akbsc", "udbsc", "dobsc")
SCENARIOS = ("hover", "figure8-fixed-arm", "figure8-moving-arm", "pick-and-place")
FULL_KEYS = ("t", "q", "v", "u_cmd", "tau_cmd_frd", "u_real", "tau_real_frd", "tau_arm",
             "rotor_thrust", "saturated", "lyapunov", "truth_m", "truth_J", "truth_d_f",
             "truth_d_tau", "alpha_ref", "p_ref_ned", "ee_world")
EVERY = 10


def full_cases() -> list[dict]:
    cases = []
    for scen in SCENARIOS:
        for ctrl in CONTROLLERS:
            for integ in ("rk4", "euler"):
                cases.append({"scenario": scen, "controller": ctrl, "integrator": integ,
                              "mode": "sampled", "duration": 0.5})
            cases.append({"scenario": scen, "controller": ctrl, "integrator": "rk4",
                          "mode": "continuous", "duration": 0.5})
    extra = [
        {"scenario": "figure8-moving-arm", "controller": "geometric", "arm": "so101"},
        {"scenario": "figure8-moving-arm", "controller": "absc-modified", "arm": "so101"},
        {"scenario": "hover", "controller": "ioabsc", "arm": "so101"},
        {"scenario": "figure8-fixed-arm", "controller": "geometric", "disturbance": "eq4.29+4.30"},
        {"scenario": "figure8-fixed-arm", "controller": "ioabsc", "disturbance": "eq4.29+4.30"},
        {"scenario": "figure8-fixed-arm", "controller": "akbsc", "disturbance": "eq4.30"},
        {"scenario": "hover", "controller": "geometric", "motor_time_constant": 0.02},
        {"scenario": "figure8-fixed-arm", "controller": "absc", "motor_time_constant": 0.02},
        {"scenario": "figure8-moving-arm", "controller": "geometric", "control_dt": 0.004},
        {"scenario": "figure8-moving-arm", "controller": "absc-modified", "control_dt": 0.002},
        # the grasp at 29 s and the release at 70 s, geometric only (long)
        {"scenario": "pick-and-place", "controller": "geometric", "duration": 71.0,
         "every": 200},
    ]
    for c in extra:
        cases.append({"integrator": "rk4", "mode": "sampled", "duration": 0.5, **c})
    return cases


def run_full(case: dict) -> dict[str, np.ndarray]:
    from sim.app.run import resolve_config
    from sim.scenarios.build import build

    overrides = {k: v for k, v in case.items() if k not in ("scenario", "every")}
    cfg = resolve_config(case["scenario"], overrides, None)
    setup = build(cfg)
    res = setup.simulator.run(setup.q0, setup.v0, cfg["duration"])
    every = case.get("every", EVERY)
    out = {}
    for k, a in res.arrays.items():
        if k in FULL_KEYS or k.startswith("est_") or k.startswith("payload"):
            out[k] = np.asarray(a)[::every]
    out["status"] = np.array(res.status)
    return out


def nominal_cases() -> list[dict]:
    cases = []
    for ctrl in CONTROLLERS:
        cases.append({"plant": "nominal", "controller": ctrl, "reference": "figure8",
                      "dt": 1e-3, "duration": 0.5})
        cases.append({"plant": "nominal", "controller": ctrl, "reference": "hover",
                      "dt": 2e-3, "duration": 0.5})
    cases.append({"plant": "translational", "controller": "ioabsc", "reference": "figure8",
                  "dt": 1e-3, "duration": 0.5})
    return cases


M_TRUE = 1.9
J_TRUE = np.array([[0.036, 0.001, -0.002], [0.001, 0.037, 0.0005], [-0.002, 0.0005, 0.053]])
J_NOM = np.diag([0.03, 0.03, 0.05])
M_NOM = 1.8
D_F = np.array([0.3, -0.2, 0.25]) / M_TRUE
D_TAU = np.array([0.03, -0.02, 0.01])


def run_nominal(case: dict) -> dict[str, np.ndarray]:
    from sim.plants.nominal import simulate_nominal, simulate_translational

    from controllers import make_controller
    from sim.references.vehicle import Figure8, Hover

    ctl = make_controller(case["controller"], M_NOM, J_NOM)
    ref = Figure8() if case["reference"] == "figure8" else Hover(p_ned=(0.0, 0.0, -1.0))
    p0 = np.array([-0.3, 0.2, -0.8])
    every = int(round(0.01 / case["dt"]))
    kw = dict(a=1.0 / M_TRUE, d_f=D_F, p0=p0, t_final=case["duration"], dt=case["dt"],
              record_every=every)
    if case["plant"] == "nominal":
        out = simulate_nominal(ctl, ref, J=J_TRUE, d_tau=D_TAU, v0=[0.1, 0.0, -0.1],
                               R0=None, omega0=[0.05, -0.02, 0.1], **kw)
    else:
        out = simulate_translational(ctl, ref, **kw)
    res = {k: np.asarray(v) for k, v in out.items() if isinstance(v, np.ndarray)}
    res.update({f"est_{k}": np.asarray(v) for k, v in out["estimates"].items()})
    res["status"] = np.array(out["status"])
    return res


def ibvs_cases() -> list[dict]:
    return [
        {"plant": "ibvs", "scenario": "ibvs-line", "noise": "none", "focal_error": 0.0,
         "duration": 0.5, "seed": 0},
        {"plant": "ibvs", "scenario": "ibvs-line", "duration": 0.5, "seed": 3},
        {"plant": "ibvs", "scenario": "ibvs-line-turn", "noise": "none", "focal_error": 0.0,
         "duration": 0.5, "seed": 0},
    ]


def run_ibvs(case: dict) -> dict[str, np.ndarray]:
    from sim.scenarios.ibvs import make_scenario
    from sim.vision.closed_loop import simulate_ibvs

    kw = {k: case[k] for k in ("noise", "focal_error") if k in case}
    sc = make_scenario(case["scenario"], duration=case["duration"], **kw)
    out = simulate_ibvs(sc, case["seed"])
    n = len(out["t"])
    res = {k: np.asarray(v)[::EVERY] for k, v in out.items()
           if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == n}
    res["status"] = np.array(out["status"])
    return res


def case_name(case: dict) -> str:
    skip = {"duration", "every", "mode", "integrator"}
    parts = [str(v) for k, v in case.items() if k not in skip]
    if case.get("duration", 0.5) != 0.5:
        parts.append(f"{case['duration']:g}s")
    parts += [case.get("integrator", ""), case.get("mode", "")]
    return "-".join(p for p in parts if p).replace(".", "p").replace("+", "_")


def main() -> None:
    import subprocess

    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=HERE).stdout.strip()
    arrays: dict[str, np.ndarray] = {}
    index = []
    todo = ([(c, run_full) for c in full_cases()] + [(c, run_nominal) for c in nominal_cases()]
            + [(c, run_ibvs) for c in ibvs_cases()])
    for i, (case, fn) in enumerate(todo):
        name = case_name(case)
        res = fn(case)
        for k, a in res.items():
            arrays[f"{name}/{k}"] = a
        index.append({"name": name, **case})
        print(f"[{i + 1}/{len(todo)}] {name}: {res['status']}", flush=True)
    np.savez_compressed(HERE / "reference.npz", **arrays)
    (HERE / "cases.json").write_text(json.dumps({"commit": commit, "every": EVERY,
                                                 "cases": index}, indent=1) + "\n")


if __name__ == "__main__":
    main()
