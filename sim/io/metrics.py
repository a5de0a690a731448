"""Summary metrics of a run (the keys of summary.json "metrics"): tracking, and IBVS (Ch. 3)."""

from __future__ import annotations

import numpy as np

from uam_pin.rotations import wrap_angles

__all__ = ["tracking_metrics", "ibvs_metrics"]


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
    return {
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
