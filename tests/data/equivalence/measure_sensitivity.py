"""How far each OLD loop case moves when its initial position moves by one ulp.

Made once, with the old loops, at the commit of ``cases.json``: writes
``sensitivity.json`` (case -> largest relative deviation over the three position
components). Run from the project root.
"""
import json
import sys

import numpy as np

sys.path.insert(0, "tests/data/equivalence")
import make_reference as mr


def rel(a, b):
    m = 0.0
    for k, x in a.items():
        y = b[k]
        if x.dtype.kind == "f" and x.shape == y.shape and x.size:
            d = np.abs(x - y) / np.maximum(np.abs(y), 1.0)
            if np.isfinite(d).any():
                m = max(m, float(np.nanmax(d)))
    return m

def full_perturbed(case, comp):
    from sim.app.run import resolve_config
    from sim.scenarios.build import build
    overrides = {k: v for k, v in case.items() if k not in ("scenario", "every")}
    cfg = resolve_config(case["scenario"], overrides, None)
    setup = build(cfg)
    q0 = setup.q0.copy()
    q0[comp] = np.nextafter(q0[comp], np.inf)
    res = setup.simulator.run(q0, setup.v0, cfg["duration"])
    every = case.get("every", mr.EVERY)
    return {k: np.asarray(a)[::every] for k, a in res.arrays.items()
            if k in mr.FULL_KEYS or k.startswith("est_") or k.startswith("payload")}

def nominal_perturbed(case, comp):
    from sim.plants.nominal import simulate_nominal, simulate_translational

    from controllers import make_controller
    from sim.references.vehicle import Figure8, Hover
    ctl = make_controller(case["controller"], mr.M_NOM, mr.J_NOM)
    ref = Figure8() if case["reference"] == "figure8" else Hover(p_ned=(0.0, 0.0, -1.0))
    p0 = np.array([-0.3, 0.2, -0.8])
    p0[comp] = np.nextafter(p0[comp], np.inf)
    every = int(round(0.01 / case["dt"]))
    kw = dict(a=1.0 / mr.M_TRUE, d_f=mr.D_F, p0=p0, t_final=case["duration"], dt=case["dt"],
              record_every=every)
    if case["plant"] == "nominal":
        out = simulate_nominal(ctl, ref, J=mr.J_TRUE, d_tau=mr.D_TAU, v0=[0.1, 0.0, -0.1],
                               R0=None, omega0=[0.05, -0.02, 0.1], **kw)
    else:
        out = simulate_translational(ctl, ref, **kw)
    res = {k: np.asarray(v) for k, v in out.items() if isinstance(v, np.ndarray)}
    res.update({f"est_{k}": np.asarray(v) for k, v in out["estimates"].items()})
    return res

ref = np.load("tests/data/equivalence/reference.npz")
out = {}
todo = [(c, full_perturbed) for c in mr.full_cases()]
todo += [(c, nominal_perturbed) for c in mr.nominal_cases()]
for case, fn in todo:
    name = mr.case_name(case)
    base = {k.split("/", 1)[1]: ref[k] for k in ref.files if k.startswith(name + "/")}
    s = 0.0
    for comp in (0, 1, 2):
        res = fn(case, comp)
        s = max(s, rel(res, base))
    out[name] = s
    print(f"{name}: {s:.2e}", flush=True)
with open("tests/data/equivalence/sensitivity.json", "w") as fh:
    json.dump(out, fh, indent=1)
