"""The experiments of the thesis as runs, each twice: as printed and as flown.

Profiles (what differs between the columns of the report):

- **Ch. 3**, as printed: ``ibvs-line-printed`` (Table 3.1 noise, the +20 % focal error,
  no torque limit: the thesis's rigid-body model; Table 3.3 gains; 4 kHz physics); as
  flown: ``ibvs-line`` (no noise, the exact focal length) with the per-axis torque limits
  of the thesis vehicle's rotors, ``ibvs.tau_max_frd = [3.3, 3.3, 0.3]`` N m (the IBVS
  loop has no rotor mixer yet). The diagnostic runs take one printed condition at a time.
- **Ch. 4**, as printed: IOABSC with ``controller_options.thesis_exact = true`` (the laws
  as derived: eq. 4.4 with the desired yaw, no saturated errors, no boxes, no tilt limits;
  the 50 rad/s low-pass differentiator), Table 4.3, ``actuators = "ideal"`` (the commanded
  wrench applied exactly); as flown: IOABSC's defaults (its robustness options,
  docs/errata/ch4.md "Saturation") on the rotor mixer. Both with the disturbances of
  Sec. 4.4: ``ch4`` on the figure-8, none for pick and place, eqs. 4.29 / 4.30.
- **Ch. 5**, as printed: Table 5.1 written out (``gains.lambda = 3``, so that no
  full-simulator override applies; k_omega = 2 is ours), Sec. 5.5's ``ch5`` disturbance
  (0.3 N, 0.3 N m) in all three scenarios, ideal actuators; as flown: the full-simulator
  gains (``FULL_SIMULATOR_GAINS``), ``ch4`` (0.3 N m of yaw is more than the rotors
  give), rotors.
- **Sec. 5.6**, as printed: the five designs of Fig. 5.20 with Table 5.1 (AKBSC
  gamma4 = 1, no truth low-pass; IOABSC thesis-exact, Table 4.3), ``ch5`` and, for the
  "time-varying disturbance" of UDBSC, eq. 4.29; ideal actuators. As flown: the designs'
  defaults and the geometric controller, ``ch4`` and eq. 4.29, rotors (``uam compare``'s
  defaults).
- **Nominal plant** (docs/tracking.md): the set-ups of ``sim.studies.reproduce.setups``.

The printed runs are continuous (the controller states inside the RK4, as the thesis's
Simscape models; dt = 1 ms), the flown ones sampled at 1 kHz (the full simulator's
default); all are recorded at 50 Hz. ``--quick`` shortens the horizons (figure-8 20 s,
the eq. 4.29/4.30 runs 15 s, pick and place 35 s, IBVS 18 s (where the rate fit of
eq. 3.17 ends), the turn 22 s, the long nominal runs to minutes) and keeps fewer seeds,
gain levels and diagnostic runs.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.references.vehicle import Figure8
from sim.studies.reproduce.runs import Run

__all__ = ["Horizons", "horizons", "all_runs", "PRINTED_CH4", "FLOWN_CH4", "CMP_DESIGNS",
           "CMP_FLOWN", "GAIN_SCALES", "TAU_MAX_FRD"]  # fmt: skip

#: Per-axis torque limits of the thesis vehicle's rotors [N m] (docs/errata/ch3.md).
TAU_MAX_FRD = [3.3, 3.3, 0.3]
_REC = {"output_rate": 50.0}
#: The thesis's simulations are Simscape models in continuous time: the printed runs
#: integrate the controller states inside the RK4 (``mode = "continuous"``). Sampled at
#: 1 kHz, forward Euler on Table 5.1's fast mass adaptation (lambda = 3) from the 3 m
#: start winds a_hat down to its floor; continuously it converges.
_PRINTED = {"mode": "continuous", "actuators": "ideal", **_REC}
PRINTED_CH4 = {"controller": "ioabsc", "controller_options": {"thesis_exact": True},
               **_PRINTED}  # fmt: skip
FLOWN_CH4 = {"controller": "ioabsc", **_REC}
#: Table 4.3's (k1, k2) and the control-gain scales of Figs. 4.3/4.4 (ours: the thesis
#: prints neither the gains nor the set-up of those figures).
K1, K2 = 1.6, 2.0
GAIN_SCALES = (1, 2, 3)


def _on_reference() -> dict:
    """The figure-8's state at t = 0 (p_d, v_d, psi_d): the start of the eq. 4.29/4.30 runs,
    whose bound is a steady-state property (from the 3-m start of Sec. 4.4, (k1, k2) x 3
    with the laws as printed asks for more than 90 deg of tilt within 0.1 s)."""
    r0 = Figure8()(0.0)
    return {"p_ned": [float(x) for x in r0.p], "v_ned": [float(x) for x in r0.v],
            "eta": [0.0, 0.0, float(r0.psi)], "omega_frd": [0.0, 0.0, 0.0]}


ON_REFERENCE = _on_reference()
#: Sec. 5.6: design -> its printed gains (Table 5.1 written out; IOABSC: Table 4.3).
CMP_DESIGNS = {
    "akbsc": {"gains": {"gamma4": 1.0}},
    "udbsc": {},
    "dobsc": {},
    "ioabsc": {"controller_options": {"thesis_exact": True}},
    "absc-modified": {"gains": {"lambda": 3.0}},
}
CMP_FLOWN = ("akbsc", "udbsc", "dobsc", "ioabsc", "absc-modified", "geometric")


@dataclass(frozen=True)
class Horizons:
    """Simulated durations [s] and how many seeds / gain levels a reproduction runs."""

    fig8: float
    tv: float  # the eq. 4.29 / 4.30 runs
    pnp: float
    ibvs: float
    turn: float
    seeds: tuple[int, ...]
    scales: tuple[int, ...]
    observer: float
    lowpass: float
    outer: float
    absc: float
    absc_gamma: float
    absc_modified: float
    pe_T5: float
    psd: bool
    all_eq429: bool  # Sec. 5.6 under eq. 4.29 with every design (else UDBSC's alone)


def horizons(quick: bool) -> Horizons:
    if quick:
        return Horizons(fig8=20.0, tv=15.0, pnp=35.0, ibvs=18.0, turn=22.0, seeds=(0,),
                        scales=(1, 3), observer=300.0, lowpass=60.0, outer=400.0, absc=30.0,
                        absc_gamma=30.0, absc_modified=60.0, pe_T5=150.0, psd=False,
                        all_eq429=False)  # fmt: skip
    return Horizons(fig8=30.0, tv=30.0, pnp=90.0, ibvs=20.0, turn=30.0, seeds=(0, 1, 2),
                    scales=GAIN_SCALES, observer=2500.0, lowpass=300.0, outer=2500.0,
                    absc=200.0, absc_gamma=60.0, absc_modified=600.0, pe_T5=150.0,
                    psd=True, all_eq429=True)  # fmt: skip


def _b(rid: str, scenario: str, title: str, **sets) -> Run:
    return Run(rid, "batch", {"scenario": scenario, "set": sets}, title)


def _i(rid: str, scenario: str, title: str, duration: float, **sets) -> Run:
    return Run(rid, "ibvs", {"scenario": scenario, "set": {"duration": duration, **sets}}, title)


def _n(rid: str, setup: str, title: str, **args) -> Run:
    return Run(rid, "nominal", {"setup": setup, "args": args}, title)


def _ch3(h: Horizons) -> list[Run]:
    lim = {"tau_max_frd": TAU_MAX_FRD}
    runs = [_i(f"ch3.line.printed.s{s}", "ibvs-line-printed",
               f"ibvs-line-printed (Table 3.1 noise, +20 % focal error), seed {s}", h.ibvs,
               seed=s) for s in h.seeds]  # fmt: skip
    runs += [
        _i("ch3.line.flown", "ibvs-line", "ibvs-line, torque limits [3.3, 3.3, 0.3] N m",
           h.ibvs, ibvs=lim),
        _i("ch3.line.focal", "ibvs-line", "ibvs-line with the +20 % focal error alone", h.ibvs,
           ibvs={"focal_error": 0.2}),
        _i("ch3.line.noise", "ibvs-line", "ibvs-line with the Table 3.1 noise alone", h.ibvs,
           ibvs={"noise": "table3.1"}),
        _i("ch3.turn.printed", "ibvs-line-turn", "ibvs-line-turn with Table 3.1 noise and the "
           "+20 % focal error", h.turn, ibvs={"noise": "table3.1", "focal_error": 0.2}),
        _i("ch3.turn.flown", "ibvs-line-turn", "ibvs-line-turn, torque limits", h.turn,
           ibvs=lim),
    ]  # fmt: skip
    if h.psd:  # the full report's diagnostics
        runs.append(_i("ch3.line.default", "ibvs-line", "ibvs-line (no noise, exact focal "
                       "length, no torque limit)", h.ibvs))
        runs += [_i(f"ch3.line.psd.s{s}", "ibvs-line", f"ibvs-line, table3.1-psd noise, +20 % "
                    f"focal error, seed {s}", h.ibvs, seed=s,
                    ibvs={"noise": "table3.1-psd", "focal_error": 0.2}) for s in (0, 1)]
    return runs


def _ch4(h: Horizons) -> list[Run]:
    runs = []
    for prof, base in (("printed", PRINTED_CH4), ("flown", FLOWN_CH4)):
        runs += [
            _b(f"ch4.fig8_fixed.{prof}", "figure8-fixed-arm", f"figure-8, arm fixed, {prof}",
               duration=h.fig8, disturbance="ch4", **base),
            _b(f"ch4.fig8_moving.{prof}", "figure8-moving-arm", f"figure-8, arm moving, {prof}",
               duration=h.fig8, disturbance="ch4", **base),
            _b(f"ch4.pnp.{prof}", "pick-and-place", f"pick and place, {prof}", duration=h.pnp,
               disturbance="none", **base),
        ]  # fmt: skip
        for dist, name in (("eq4.29", "eq429"), ("eq4.29+4.30", "eq429_430")):
            for s in h.scales:
                gains = {} if s == 1 else {"k1": K1 * s, "k2": K2 * s}
                runs.append(_b(f"ch4.{name}.s{s}.{prof}", "figure8-fixed-arm",
                               f"figure-8, arm fixed, from the reference, {dist}, (k1, k2) x "
                               f"{s}, {prof}", duration=h.tv, disturbance=dist, gains=gains,
                               initial=ON_REFERENCE, **base))  # fmt: skip
        runs.append(_b(f"ch4.eq429_430.adapt.{prof}", "figure8-fixed-arm",
                       f"figure-8, arm fixed, from the reference, eq4.29+4.30, (lambda, k_df) "
                       f"x 4, {prof}", duration=h.tv, disturbance="eq4.29+4.30",
                       gains={"lambda": 0.0055 * 4, "k_df": 4.0}, initial=ON_REFERENCE,
                       **base))  # fmt: skip
    runs += [
        _n("nom.ioabsc.observer", "ioabsc_cascade", "IOABSC cascade, observer differentiator",
           differentiator="observer", t_final=h.observer),
        _n("nom.ioabsc.lowpass", "ioabsc_cascade", "IOABSC cascade, 50 rad/s low-pass "
           "differentiator", differentiator="lowpass", t_final=h.lowpass),
        _n("nom.ioabsc.outer", "ioabsc_outer", "IOABSC outer loop, perfect inner loop",
           t_final=h.outer),
        _n("nom.ioabsc.pe.T5", "ioabsc_pe", "IOABSC outer loop on the figure-8 with T = 5 s",
           reference="5.0", t_final=h.pe_T5),
        _n("nom.ioabsc.pe.T10", "ioabsc_pe", "IOABSC outer loop on the thesis figure-8",
           reference="10.0", t_final=40.0),
        _n("nom.ioabsc.pe.hover", "ioabsc_pe", "IOABSC outer loop in hover", reference="hover",
           t_final=25.0),
        _n("nom.ioabsc.floor.lowpass", "ioabsc_floor", "IOABSC, exact frozen estimates, "
           "low-pass differentiator", differentiator="lowpass"),
        _n("nom.ioabsc.floor.observer", "ioabsc_floor", "IOABSC, exact frozen estimates, "
           "observer differentiator", differentiator="observer"),
    ]  # fmt: skip
    return runs


def _ch5(h: Horizons) -> list[Run]:
    runs = []
    for design, key in (("absc", "absc"), ("absc-modified", "absc_modified")):
        for prof, extra in (
            ("printed", {"gains": {"lambda": 3.0}, "disturbance": "ch5", **_PRINTED}),
            ("flown", {"disturbance": "ch4"}),
        ):
            for scen, name, dur in (("figure8-fixed-arm", "fig8_fixed", h.fig8),
                                    ("figure8-moving-arm", "fig8_moving", h.fig8),
                                    ("pick-and-place", "pnp", h.pnp)):  # fmt: skip
                runs.append(_b(f"ch5.{key}.{name}.{prof}", scen, f"{design}, {scen}, {prof}",
                               controller=design, duration=dur, **{**_REC, **extra}))
    for dist, dname in (("ch5", "ch5"), ("eq4.29", "eq429")):
        for design, sets in CMP_DESIGNS.items():
            if dname == "eq429" and not h.all_eq429 and design != "udbsc":
                continue
            runs.append(_b(f"ch5.cmp.printed.{dname}.{design}", "figure8-moving-arm",
                           f"Sec. 5.6 {design}, {dist}, printed", controller=design,
                           duration=h.fig8, disturbance=dist, **sets, **_PRINTED))
    for dist, dname in (("ch4", "ch4"), ("eq4.29", "eq429")):
        for design in CMP_FLOWN:
            if dname == "eq429" and not h.all_eq429 and design != "udbsc":
                continue
            runs.append(_b(f"ch5.cmp.flown.{dname}.{design}", "figure8-moving-arm",
                           f"Sec. 5.6 {design}, {dist}, flown", controller=design,
                           duration=h.fig8, disturbance=dist, **_REC))
    runs += [
        _n("nom.absc", "absc", "ABSC, Table 5.1", t_final=h.absc),
        _n("nom.absc_gamma", "absc", "ABSC, Table 5.1 with Gamma = 0.02", t_final=h.absc_gamma,
           gains={"Gamma": 0.02}),
        _n("nom.absc_modified", "absc_modified", "modified ABSC, Table 5.1",
           t_final=h.absc_modified),
    ]  # fmt: skip
    return runs


def all_runs(quick: bool) -> dict[str, Run]:
    """Every run of a reproduction, by id."""
    h = horizons(quick)
    return {r.id: r for r in (*_ch3(h), *_ch4(h), *_ch5(h))}
