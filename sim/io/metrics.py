"""Summary metrics of a run (the keys of summary.json "metrics")."""

from __future__ import annotations

import numpy as np

from uam_pin.rotations import wrap_angles

__all__ = ["tracking_metrics"]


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
