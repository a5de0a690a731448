"""Summary metrics of a run (the keys of summary.json "metrics"): tracking, and IBVS (Ch. 3)."""

from __future__ import annotations

import numpy as np

from uam_pin.rotations import wrap_angles

__all__ = ["TRACKING_METRICS", "tracking_metrics", "ibvs_metrics", "quality_warnings"]

#: The keys of :func:`tracking_metrics` (what a sweep's ``[success]`` may bound).
TRACKING_METRICS = (
    "yaw_error_at_end_rad",
    "arm_error_at_end_rad",
    "rms_position_error_m",
    "max_position_error_m",
    "max_position_error_after_settle_m",
    "settle_time_s",
    "final_position_error_m",
    "rms_yaw_error_rad",
    "integral_abs_position_error_m_s",
    "saturation_fraction",
    "real_time_factor",
    "simulated_time_s",
)


def tracking_metrics(arrays: dict, settle_time: float, wall_time_s: float) -> dict:
    """Position/yaw tracking, saturation and speed over the whole run.

    Args:
        arrays: result arrays (``t``, ``p_ned``, ``p_ref_ned``, ``eta``, ``psi_ref``,
            ``saturated``).
        settle_time: start [s] of the "after settle" window.
        wall_time_s: wall-clock time of the simulation [s].

    Returns:
        A dict of floats; NaN where a window is empty.
    """
    t = arrays["t"]
    if t.shape[0] == 0:
        return {"samples": 0}
    e = np.linalg.norm(arrays["p_ned"] - arrays["p_ref_ned"], axis=1)
    e_yaw = wrap_angles(arrays["eta"][:, 2] - arrays["psi_ref"])
    after = t >= settle_time
    dt = np.diff(t, prepend=t[0])
    e_arm = _arm_error(arrays)
    end = _end_window(t, settle_time)
    return {
        "yaw_error_at_end_rad": float(np.max(np.abs(e_yaw[end]))) if end.any() else float("nan"),
        "arm_error_at_end_rad": float(np.max(e_arm[end]))
        if end.any() and e_arm.size
        else float("nan"),
        "rms_position_error_m": float(np.sqrt(np.mean(e**2))),
        "max_position_error_m": float(np.max(e)),
        "max_position_error_after_settle_m": float(np.max(e[after]))
        if after.any()
        else float("nan"),
        "settle_time_s": float(settle_time),
        "final_position_error_m": float(e[-1]),
        "rms_yaw_error_rad": float(np.sqrt(np.nanmean(e_yaw**2))),
        "integral_abs_position_error_m_s": float(np.sum(e * dt)),
        "saturation_fraction": float(np.mean(arrays["saturated"])),
        "real_time_factor": float(t[-1] / wall_time_s) if wall_time_s > 0 else float("nan"),
        "simulated_time_s": float(t[-1]),
    }


def _end_window(t: np.ndarray, settle_time: float) -> np.ndarray:
    """The samples of the run's last second, if it is after ``settle_time`` (empty if
    the run ends before it). What is still off there did not settle; a transient after
    a reference step earlier in the run (pick-and-place turns by pi/2 at 80 s) does not
    count."""
    return t >= max(settle_time, float(t[-1]) - 1.0)


def _arm_error(arrays: dict) -> np.ndarray:
    """(n,) largest |alpha - alpha_ref| over the joints per sample [rad]; empty without an arm."""
    alpha, ref = arrays.get("alpha"), arrays.get("alpha_ref")
    if alpha is None or ref is None or alpha.ndim != 2 or alpha.shape[1] == 0:
        return np.zeros(0)
    return np.max(np.abs(alpha - ref), axis=1)


#: A completed run is flagged (summary.json ``warnings``) when the rotors saturate in
#: more than this share of the samples,
SATURATION_WARNING = 0.2
#: when the yaw error in the run's last second (``_end_window``) exceeds this [rad],
YAW_WARNING_RAD = 0.1
#: or when an arm joint is further than this from its reference there [rad].
ARM_WARNING_RAD = 0.1


def quality_warnings(metrics: dict, arrays: dict, joint_names=()) -> list[str]:
    """What makes a completed state-feedback run poor, one line each (empty if none).

    Args:
        metrics: :func:`tracking_metrics` of the run.
        arrays: its arrays (for the worst arm joint's name).
        joint_names: the arm's joint names.
    """
    notes = []
    sat = metrics.get("saturation_fraction")
    if sat is not None and sat > SATURATION_WARNING:
        notes.append(
            f"the rotors saturated in {100 * sat:.0f} % of the samples (more than "
            f"{100 * SATURATION_WARNING:.0f} %): the controller asks for more than they give"
        )
    yaw = metrics.get("yaw_error_at_end_rad")
    if yaw is not None and yaw > YAW_WARNING_RAD:
        notes.append(
            f"the yaw error did not settle: still up to {yaw:.3g} rad in the last second "
            f"(more than {YAW_WARNING_RAD:g} rad)"
        )
    arm = metrics.get("arm_error_at_end_rad")
    if arm is not None and arm > ARM_WARNING_RAD:
        end = _end_window(arrays["t"], metrics.get("settle_time_s", 0.0))
        err = np.abs(arrays["alpha"] - arrays["alpha_ref"])[end]
        j = int(np.argmax(np.max(err, axis=0)))
        name = joint_names[j] if j < len(joint_names) else f"joint {j}"
        notes.append(
            f"the arm is far off its reference: {name} still up to {arm:.3g} rad in the last "
            f"second (more than {ARM_WARNING_RAD:g} rad)"
        )
    return notes


def ibvs_metrics(result: dict, t_settle: float = 10.0) -> dict:
    """The ibvs_* metrics after ``t_settle`` [s] of a ``simulate_ibvs`` result (the thesis's
    Sec. 3.3 claims are ``sim.scenarios.ibvs.THESIS_BOUNDS``).

    Feature errors are the noise-free ones (true image), since Table 3.1 noise alone
    (std 0.18 on e_l) exceeds the printed bounds; the measured ones are reported too.
    ``ibvs_p3_final`` is the last NED height [m] (thesis: -6).
    """
    t = result["t"]
    sel = t >= t_settle
    out: dict = {"ibvs_status": result["status"], "ibvs_t_lost": float(result["t_lost"])}
    if not np.any(sel):
        return out
    ft = result["features_true"][sel]
    fm = result["features"][sel]
    out.update(
        ibvs_abs_e_psi_max=float(np.max(np.abs(ft[:, 0]))),
        ibvs_abs_e_h_max=float(np.max(np.abs(ft[:, 1] - 1.0))),
        ibvs_abs_e_l_max=float(np.max(np.abs(ft[:, 2]))),
        ibvs_meas_abs_e_psi_max=float(np.max(np.abs(fm[:, 0]))),
        ibvs_meas_abs_e_h_max=float(np.max(np.abs(fm[:, 1] - 1.0))),
        ibvs_meas_abs_e_l_max=float(np.max(np.abs(fm[:, 2]))),
        ibvs_p3_final=float(result["p_ned"][-1, 2]),
        ibvs_p3_mean=float(np.mean(result["p_ned"][sel, 2])),
        ibvs_lateral_error_max=float(np.max(np.abs(result["lateral_error"][sel]))),
        ibvs_height_error_max=float(np.max(np.abs(result["height_error"][sel]))),
        ibvs_lateral_error_mean=float(np.mean(result["lateral_error"][sel])),
        ibvs_height_error_mean=float(np.mean(result["height_error"][sel])),
        ibvs_D_h_hat_final=float(result["est_D_h_hat"][-1]),
        ibvs_D_l_hat_final=float(result["est_D_l_hat"][-1]),
        ibvs_D_h_true=float(result["D_h"][-1]),
        ibvs_D_l_true=float(result["D_l"][-1]),
    )
    return out
