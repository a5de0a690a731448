"""The UAM model: a Pinocchio free-flyer model and the thesis's dynamics terms.

``UAM.load()`` composes the thesis quadrotor (Table 4.1) with the thesis 2-DOF arm
(Table 4.2). Terms come out in the thesis coordinates ``x = [p^n, eta, alpha]``
(NED/FRD, eq. 2.40): ``M`` (eq. 2.46), ``C`` (Sec. 2.2.4), ``G``, the UAM-V mass
and inertia ``m``, ``J_eta_eta`` and the coupling terms ``d_f``, ``d_tau`` (eq. 2.50).
They are computed from Pinocchio through the velocity map ``v_pin = J(x) xdot`` of
``uam_pin.frames``: ``M = J^T M_pin J``, ``C = J^T (M_pin Jdot + C_pin J)``,
``G = J^T g_pin``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

from uam_pin.arms import arm_spec, vehicle_path
from uam_pin.compose_cache import compose_cached
from uam_pin.errors import InputError, ThrustToWeightError, UamWarning, UrdfError
from uam_pin.frames import (
    T_FLIP,
    _as_vector,
    from_thesis,
    velocity_map,
    velocity_map_dot,
)
from uam_pin.jit import njit
from uam_pin.rotations import R_ned_frd_of_quat
from uam_pin.rotors import RotorSet, load_rotor_sidecar
from uam_pin.types import TRUTH_D_F, TRUTH_D_TAU, TRUTH_J, TRUTH_M, TRUTH_SIZE

__all__ = [
    "UAM",
    "GRAVITY",
    "HOVER_LIMIT",
    "base_wrench_row",
    "base_wrench_rows",
    "coupling_row",
    "coupling_rows",
]

#: Gravitational acceleration [m/s^2] (thesis g, +e3 in NED).
GRAVITY = 9.81

#: Default largest share of the total rotor thrust that hovering may need.
HOVER_LIMIT = 0.8


class UAM:
    """A multirotor with an n-DOF arm, as a Pinocchio model plus thesis terms.

    Build it with ``UAM.load``. Attributes: ``model``, ``data`` (Pinocchio),
    ``n_arm``, ``arm_joint_names``, ``urdf`` (composed URDF text), ``rotors``,
    ``ee_frame``, ``arm_lower``/``arm_upper`` [rad].
    """

    def __init__(
        self,
        composed,
        vehicle_file: Path,
        arm_name: str | None,
        rotors_cfg: dict,
        arm_file: Path | None = None,
    ):
        self.urdf: str = composed.text
        self.vehicle_file = Path(vehicle_file)
        self.arm_file = None if arm_file is None else Path(arm_file)
        self.arm_name = arm_name
        #: the ArmSpec (None: bare vehicle) and the mount flown ({"xyz", "rpy"}), set by load.
        self.arm_spec = None
        self.mount: dict | None = None
        self.root_link = composed.root_link
        self.ee_frame: str | None = composed.ee_frame
        self.package_dirs = composed.package_dirs
        self.missing_meshes = composed.missing_meshes
        self.model: pin.Model = pin.buildModelFromXML(self.urdf, pin.JointModelFreeFlyer())
        self.model.gravity.linear = np.array([0.0, 0.0, -GRAVITY])
        self.data: pin.Data = self.model.createData()
        if self.model.nq != self.model.nv + 1:
            wide = [
                self.model.names[i]
                for i in range(2, self.model.njoints)
                if self.model.joints[i].nq != self.model.joints[i].nv
            ]
            raise UrdfError(
                f"{self.arm_file or vehicle_file}: arm joints {wide} have more coordinates "
                "than degrees of freedom (e.g. spherical joints); the thesis coordinates "
                "need one angle per joint: use revolute, continuous or prismatic joints"
            )
        self.n_arm = self.model.nv - 6
        self.arm_joint_names = [self.model.names[i] for i in range(2, self.model.njoints)]
        #: joint name -> why it has no bounds (see uam_pin.compose); limits (-inf, inf).
        self.unlimited_joints: dict[str, str] = dict(getattr(composed, "unlimited_joints", ()))
        self._unbound_joints()
        self.arm_lower = np.array(self.model.lowerPositionLimit[7:])
        self.arm_upper = np.array(self.model.upperPositionLimit[7:])
        self.vehicle_mass = composed.vehicle_mass
        self._inertias0 = [pin.Inertia(inertia) for inertia in self.model.inertias]
        self.payload_mass = 0.0
        self._inertias0_mass = float(sum(inertia.mass for inertia in self.model.inertias))
        self.rotors = self._rotor_set(rotors_cfg)
        if self.ee_frame is not None and not self.model.existFrame(self.ee_frame):
            raise UrdfError(f"{vehicle_file}: end-effector frame {self.ee_frame!r} not found")

    def _unbound_joints(self) -> None:
        """Limits (-inf, inf) for the unlimited joints; a warning for each guessed one."""
        guessed = []
        for name, reason in self.unlimited_joints.items():
            q_index = 7 + self.arm_joint_names.index(name)
            self.model.lowerPositionLimit[q_index] = -np.inf
            self.model.upperPositionLimit[q_index] = np.inf
            if reason != "continuous":
                guessed.append(f"{name!r} ({reason})")
        if guessed:
            warnings.warn(
                f"{self.arm_file or 'arm URDF'}: joint{'s' if len(guessed) > 1 else ''} "
                f"{', '.join(guessed)} without usable bounds: flown as unlimited; give "
                "<limit lower=... upper=...> to bound them",
                UamWarning,
                stacklevel=4,
            )

    # ------------------------------------------------------------------ building
    @classmethod
    def load(
        cls,
        vehicle: str | Path = "thesis",
        arm: str | Path | None = "thesis",
        mount: dict | None = None,
        *,
        check_thrust: bool = True,
        hover_limit: float = HOVER_LIMIT,
    ) -> UAM:
        """Compose a vehicle and an arm and build the model.

        Args:
            vehicle: "thesis" (Table 4.1), "ibvs" (Table 3.2), "hexarotor" (a heavy-lift
                vehicle, not in the thesis, that carries z1) or a URDF path with a rotor
                sidecar (.toml) beside it.
            arm: a known arm name ("thesis", "flying_arm_2", "so100", "so101", or "z1"
                on vehicle "hexarotor"), a URDF path, or None / "none" for the bare
                vehicle.
            mount: ``{"xyz": (x, y, z), "rpy": (r, p, y)}`` placement of the arm root
                in the body FLU frame [m], [rad]; missing keys take the arm's default.
            check_thrust: refuse a UAM whose hover needs more than ``hover_limit``
                of the total rotor thrust.
            hover_limit: that share, in (0, 1].

        Raises:
            UrdfError, UnknownArmError, MountError: bad URDFs or names.
            ThrustToWeightError: the UAM cannot hover with margin.
        """
        vpath = vehicle_path(vehicle)
        spec = None if arm is None or str(arm).lower() == "none" else arm_spec(arm)
        mount = dict(mount or {})
        unknown = set(mount) - {"xyz", "rpy"}
        if unknown:
            raise InputError(f"mount: unknown keys {sorted(unknown)}; expected 'xyz' and 'rpy'")
        xyz = None if "xyz" not in mount else _as_vector("mount.xyz", mount["xyz"], 3)
        rpy = None if "rpy" not in mount else _as_vector("mount.rpy", mount["rpy"], 3)
        composed = compose_cached(vpath, spec, xyz, rpy)  # warm: no yourdfpy import
        uam = cls(
            composed,
            vpath,
            None if spec is None else spec.name,
            load_rotor_sidecar(vpath),
            arm_file=None if spec is None else spec.path,
        )
        uam.arm_spec = spec
        if spec is not None:  # the placement flown: the option given, else the arm's default
            uam.mount = {
                "xyz": tuple(spec.mount_xyz if xyz is None else xyz),
                "rpy": tuple(spec.mount_rpy if rpy is None else rpy),
            }
        if not 0.0 < hover_limit <= 1.0:
            raise InputError(f"hover_limit must be in (0, 1], got {hover_limit}")
        if check_thrust:
            uam.check_thrust_to_weight(hover_limit)
        return uam

    def _rotor_set(self, cfg: dict) -> RotorSet:
        positions, axes = [], []
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, pin.neutral(self.model))
        base = data.oMi[1]
        for name in cfg["frames"]:
            if not self.model.existFrame(name):
                raise UrdfError(
                    f"{self.vehicle_file}: rotor frame {name!r} of {cfg['sidecar']} not found "
                    "in the URDF; declare it as a fixed link/frame"
                )
            placement = base.actInv(data.oMf[self.model.getFrameId(name)])
            positions.append(placement.translation.copy())
            axes.append(placement.rotation[:, 2].copy())
        spin = np.array([1.0 if s == "ccw" else -1.0 for s in cfg["spin"]])
        return RotorSet(
            frames=tuple(cfg["frames"]),
            positions_flu=np.array(positions),
            axes_flu=np.array(axes),
            spin=spin,
            k_u=float(cfg["k_u"]),
            k_tau_over_k_u=float(cfg["k_tau_over_k_u"]),
            f_max=float(cfg["f_max"]),
            f_min=float(cfg.get("f_min", 0.0)),
        )

    def check_thrust_to_weight(self, hover_limit: float = HOVER_LIMIT) -> float:
        """Return hover thrust / total max thrust; raise if above ``hover_limit``."""
        weight = self.total_mass * GRAVITY
        ratio = weight / self.rotors.total_f_max
        if ratio > hover_limit:
            raise ThrustToWeightError(
                f"UAM {self.name!r} weighs {weight:.1f} N ({self.total_mass:.3f} kg) but its "
                f"rotors give at most {self.rotors.total_f_max:.1f} N: hovering needs "
                f"{100 * ratio:.0f} % of the maximum thrust, above the {100 * hover_limit:.0f} % "
                "limit. Use a lighter arm or a stronger vehicle (vehicle 'hexarotor' gives "
                "180 N), or pass check_thrust=False (--no-thrust-check) to fly it anyway."
            )
        return ratio

    # ------------------------------------------------------------------ properties
    @property
    def name(self) -> str:
        """``vehicle+arm`` name."""
        return f"{self.vehicle_file.stem}+{self.arm_name or 'none'}"

    @property
    def nq(self) -> int:
        """Pinocchio configuration size (7 + n_arm)."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Pinocchio velocity size (6 + n_arm)."""
        return self.model.nv

    @property
    def total_mass(self) -> float:
        """Mass of vehicle + arm (+ attached payload) [kg] (m of eq. 2.50)."""
        return self._inertias0_mass + self.payload_mass

    def neutral_q(self, alpha=None) -> np.ndarray:
        """q with the base at the origin, level, and joint angles ``alpha`` (default 0)."""
        q = pin.neutral(self.model)
        q[7:] = 0.0
        if alpha is not None:
            q[7:] = _as_vector("alpha", alpha, self.n_arm)
        return q

    def dynamics_urdf(self) -> str:
        """URDF for other engines: no meshes, a ``floating`` joint from a ``world`` link."""
        from uam_pin.compose import dynamics_only_urdf

        return dynamics_only_urdf(self.urdf, self.root_link)

    # ------------------------------------------------------------------ thesis terms
    def _x(self, x) -> np.ndarray:
        return _as_vector("x", x, 6 + self.n_arm)

    def _xdot(self, xdot, name="xdot") -> np.ndarray:
        return _as_vector(name, xdot, 6 + self.n_arm)

    def _mass_matrix_pin(self, q) -> np.ndarray:
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def M(self, x) -> np.ndarray:
        """Inertia matrix of eq. 2.46 in thesis coordinates, (6+n, 6+n)."""
        x = self._x(x)
        q, _ = from_thesis(x, np.zeros_like(x))
        J = velocity_map(x[3:6], self.n_arm)
        return J.T @ self._mass_matrix_pin(q) @ J

    def C(self, x, xdot) -> np.ndarray:
        """Coriolis-centrifugal matrix (Sec. 2.2.4) with ``M_dot - 2C`` skew-symmetric.

        ``C xdot`` equals the velocity terms of the Euler-Lagrange equations 2.39.
        """
        x, xdot = self._x(x), self._xdot(xdot)
        q, v = from_thesis(x, xdot)
        J = velocity_map(x[3:6], self.n_arm)
        Jd = velocity_map_dot(x[3:6], xdot[3:6], self.n_arm)
        C_pin = pin.computeCoriolisMatrix(self.model, self.data, q, v)
        return J.T @ (self._mass_matrix_pin(q) @ Jd + C_pin @ J)

    def G(self, x) -> np.ndarray:
        """Gravity vector dP/dx (P of eq. 2.41), (6+n,)."""
        x = self._x(x)
        q, _ = from_thesis(x, np.zeros_like(x))
        J = velocity_map(x[3:6], self.n_arm)
        return J.T @ pin.computeGeneralizedGravity(self.model, self.data, q)

    def vehicle_inertia(self, alpha) -> tuple[float, np.ndarray]:
        """UAM-V parameters of eq. 2.50: (m [kg], J_eta_eta (3, 3) [kg m^2]).

        J_eta_eta = J_q + sum_i (R J_Li R^T - m_Li S(p_Li)^2) (eq. 2.46) is the
        inertia of the whole UAM about the body origin, in FRD.
        """
        q = self.neutral_q(alpha)
        M = self._mass_matrix_pin(q)
        return float(M[0, 0]), T_FLIP @ M[3:6, 3:6] @ T_FLIP

    def coupling(self, x, xdot, xddot, f_ext_ned=None, tau_ext_frd=None):
        """Coupling terms (d_f, d_tau) of eq. 2.50 along the motion (x, xdot, xddot).

        With them, ``v_dot = g e3 - a u R e3 + d_f`` and
        ``J omega_dot = -omega x J omega + tau_q + d_tau`` hold exactly, a = 1/m,
        J = J_eta_eta(alpha). They depend on the motion and the external wrench
        (world force ``f_ext_ned`` [N] at the body origin, body torque
        ``tau_ext_frd`` [N m]), not on the inputs.

        Returns:
            d_f (3,) [m/s^2] in NED, d_tau (3,) [N m] in FRD.
        """
        x, xdot = self._x(x), self._xdot(xdot)
        xddot = self._xdot(xddot, "xddot")
        q, v = from_thesis(x, xdot)
        J = velocity_map(x[3:6], self.n_arm)
        Jd = velocity_map_dot(x[3:6], xdot[3:6], self.n_arm)
        return self.coupling_pin(q, v, J @ xddot + Jd @ xdot, f_ext_ned, tau_ext_frd)

    def coupling_pin(self, q, v, a, f_ext_ned=None, tau_ext_frd=None):
        """``coupling`` from Pinocchio's (q, v, v_dot); see ``coupling``.

        The K = 1 view of :func:`coupling_rows` (RNEA and CRBA on this model).
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        a = _as_vector("a", a, self.nv)
        w_ext = np.zeros((1, 6))
        if f_ext_ned is not None:
            w_ext[0, 0:3] = _as_vector("f_ext_ned", f_ext_ned, 3)
        if tau_ext_frd is not None:
            w_ext[0, 3:6] = _as_vector("tau_ext_frd", tau_ext_frd, 3)
        tau = pin.rnea(self.model, self.data, q, v, a).reshape(1, -1)  # force the motion needs
        M = pin.crba(self.model, self.data, q)  # upper triangle
        out = np.empty((1, TRUTH_SIZE))
        coupling_rows(
            q.reshape(1, -1), v.reshape(1, -1), a.reshape(1, -1), tau, mass_rows(M)[None],
            w_ext, out, _ACTIVE_ONE,
        )  # fmt: skip
        d_f, d_tau = out[0, TRUTH_D_F : TRUTH_D_F + 3], out[0, TRUTH_D_TAU : TRUTH_D_TAU + 3]
        return d_f.copy(), d_tau.copy()

    def base_wrench_pin(self, u, tau_frd, f_ext_ned, tau_ext_frd, q) -> np.ndarray:
        """Generalized force on the free-flyer base in Pinocchio's LOCAL coordinates.

        Thrust u [N] along -b3 (FRD) = +z (FLU), body torque tau_frd [N m], world
        force f_ext_ned [N] at the body origin and body torque tau_ext_frd (eq. 2.5).
        The K = 1 view of :func:`base_wrench_rows`.
        """
        out = np.empty(6)
        base_wrench_row(
            float(u), np.asarray(tau_frd, dtype=float), np.asarray(f_ext_ned, dtype=float),
            np.asarray(tau_ext_frd, dtype=float), np.asarray(q, dtype=float), out,
        )  # fmt: skip
        return out

    # ------------------------------------------------------------------ payload
    def ee_frame_id(self) -> int:
        """Pinocchio frame id of the end effector."""
        if self.ee_frame is None:
            raise InputError(f"UAM {self.name!r} has no end-effector frame (bare vehicle)")
        return self.model.getFrameId(self.ee_frame)

    def attach_payload(self, mass: float, inertia_com, com_in_frame=(0.0, 0.0, 0.0), frame=None):
        """Rigidly attach a payload to a frame (default: the end effector).

        The payload's spatial inertia is added to the body that carries the frame.

        Args:
            mass: payload mass [kg], > 0.
            inertia_com: (3, 3) inertia about its COM in the frame's axes [kg m^2].
            com_in_frame: (3,) its COM in the frame [m].
            frame: frame name; None for the end effector.
        """
        if self.payload_mass:
            raise InputError("a payload is already attached; detach it first")
        mass = float(mass)
        if not np.isfinite(mass) or mass <= 0:
            raise InputError(f"payload mass must be positive and finite, got {mass}")
        inertia_com = np.asarray(inertia_com, float)
        if inertia_com.shape != (3, 3) or not np.all(np.isfinite(inertia_com)):
            raise InputError(f"payload inertia must be a finite (3, 3) matrix, got {inertia_com}")
        com = _as_vector("com_in_frame", com_in_frame, 3)
        fid = self.ee_frame_id() if frame is None else self._frame_id(frame)
        fr = self.model.frames[fid]
        joint = fr.parentJoint
        payload = pin.Inertia(mass, com, inertia_com)
        self.model.inertias[joint] = self.model.inertias[joint] + fr.placement.act(payload)
        self.payload_mass = mass
        self._payload_joint = joint

    def detach_payload(self) -> None:
        """Remove the payload: restores the original inertias bitwise."""
        for i, inertia in enumerate(self._inertias0):
            self.model.inertias[i] = pin.Inertia(inertia)
        self.payload_mass = 0.0

    def _frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise InputError(f"frame {name!r} not found in UAM {self.name!r}")
        return self.model.getFrameId(name)

    # ------------------------------------------------------------------ summary
    def summary(self) -> str:
        """A human-readable summary: masses, J_eta_eta at alpha = 0, joints, frames."""
        m, J = self.vehicle_inertia(np.zeros(self.n_arm))
        ratio = self.total_mass * GRAVITY / self.rotors.total_f_max
        lines = [
            f"UAM {self.name}",
            f"  total mass       {self.total_mass:.4f} kg (vehicle {self.vehicle_mass:.4f} kg, "
            f"arm {self.total_mass - self.vehicle_mass:.4f} kg)",
            f"  hover thrust     {100 * ratio:.1f} % of {self.rotors.total_f_max:.1f} N",
            "  J_eta_eta(alpha=0) [kg m^2], FRD, about the body origin:",
            *[f"    [{row[0]: .6f} {row[1]: .6f} {row[2]: .6f}]" for row in J],
            f"  DOF              6 + {self.n_arm} (nq = {self.nq}, nv = {self.nv})",
        ]
        for name, lo, hi in zip(self.arm_joint_names, self.arm_lower, self.arm_upper, strict=True):
            why = self.unlimited_joints.get(name)
            if why is None:
                lines.append(f"  joint {name:<28s} [{lo: .3f}, {hi: .3f}] rad")
            elif why == "continuous":
                lines.append(f"  joint {name:<28s} continuous (unlimited)")
            else:
                lines.append(f"  joint {name:<28s} unlimited (URDF: {why})")
        if self.mount is not None:
            xyz, rpy = (", ".join(f"{v:g}" for v in self.mount[k]) for k in ("xyz", "rpy"))
            lines.append(f"  arm mount        xyz [{xyz}] m, rpy [{rpy}] rad (FLU)")
            if self.arm_spec is not None and self.arm_spec.note:
                lines.append(f"                   {self.arm_spec.note}")
        lines.append(f"  end effector     {self.ee_frame}")
        lines.append(f"  rotors           {', '.join(self.rotors.frames)}")
        frames = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
        lines.append(f"  body frames      {', '.join(frames)}")
        return "\n".join(lines)


# ---------------------------------------------------------------------------------
# Batch kernels (DESIGN.md § Batch-first): one row per vehicle, scalars only, so the
# compiled and the Python code (UAM_NO_JIT=1) give the same bits.

_ACTIVE_ONE = np.ones(1, dtype=np.bool_)
#: Index of the entries of the CRBA's upper triangle a mass row holds: M[0, 0] and the
#: rotational block M[3:6, 3:6] (Pinocchio LOCAL, FLU) as 00, 01, 02, 11, 12, 22.
MASS_ROW_SIZE = 7


@njit(cache=True)
def mass_row_into(M, out):
    """The mass row (MASS_ROW_SIZE,) of a CRBA result M into ``out`` (the upper triangle is
    read): the total mass and the base's rotational block."""
    out[0], out[1], out[2], out[3] = M[0, 0], M[3, 3], M[3, 4], M[3, 5]
    out[4], out[5], out[6] = M[4, 4], M[4, 5], M[5, 5]


def mass_rows(M: np.ndarray) -> np.ndarray:
    """The mass row (MASS_ROW_SIZE,) of a CRBA result (its upper triangle is read)."""
    out = np.empty(MASS_ROW_SIZE)
    mass_row_into(np.asarray(M, dtype=float), out)
    return out


@njit(cache=True)
def base_wrench_row(u, tau_frd, f_ext_ned, tau_ext_frd, q, out):
    """Generalized force (6,) on the free-flyer base, LOCAL, written into ``out[0:6]``.

    Thrust u [N] along -b3 (FRD) = +z (FLU), body torque tau_frd (3,) [N m], world force
    f_ext_ned (3,) [N] at the body origin and body torque tau_ext_frd (3,) (eq. 2.5); q
    the configuration (its quaternion q[3:7] is normalized here, Eigen's formula).
    """
    fx, fy, fz = f_ext_ned[0], f_ext_ned[1], f_ext_ned[2]
    if fx == 0.0 and fy == 0.0 and fz == 0.0:
        out[0] = 0.0
        out[1] = 0.0
        out[2] = u
    else:  # R_world_flu^T (T f_ned), R of the normalized quaternion (Eigen's formula)
        x, y, z, w = q[3], q[4], q[5], q[6]
        n = math.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / n, y / n, z / n, w / n
        tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
        twx, twy, twz = tx * w, ty * w, tz * w
        txx, txy, txz = tx * x, ty * x, tz * x
        tyy, tyz, tzz = ty * y, tz * y, tz * z
        fy, fz = -fy, -fz  # NED -> NWU world
        out[0] = (1.0 - (tyy + tzz)) * fx + (txy + twz) * fy + (txz - twy) * fz
        out[1] = (txy - twz) * fx + (1.0 - (txx + tzz)) * fy + (tyz + twx) * fz
        out[2] = (txz + twy) * fx + (tyz - twx) * fy + (1.0 - (txx + tyy)) * fz + u
    out[3] = tau_frd[0] + tau_ext_frd[0]  # FRD -> FLU: T = diag(1, -1, -1)
    out[4] = -(tau_frd[1] + tau_ext_frd[1])
    out[5] = -(tau_frd[2] + tau_ext_frd[2])


@njit(cache=True)
def base_wrench_rows(CMD, WEXT, Q, TAU, active):
    """:func:`base_wrench_row` over a batch into ``TAU[:, 0:6]``.

    Args:
        CMD: (K, >= 4) realized thrust u [N] and torque tau_frd (3,) [N m] (``CMD_*``).
        WEXT: (K, 6) external force f_ext_ned [N] and torque tau_ext_frd [N m].
        Q: (K, nq) configurations; TAU: (K, nv) generalized forces (first 6 written).
        active: (K,) bool; inactive rows are skipped.
    """
    for k in range(Q.shape[0]):
        if active[k]:
            base_wrench_row(CMD[k, 0], CMD[k, 1:4], WEXT[k, 0:3], WEXT[k, 3:6], Q[k], TAU[k])


@njit(cache=True)
def coupling_row(q, v, a, tau, mass, w_ext, out):
    """Truth row (``TRUTH_*``) of eq. 2.50 at Pinocchio's (q, v, v_dot).

    Args:
        q, v, a: configuration, velocity (LOCAL) and its derivative.
        tau: (nv,) RNEA(q, v, a), the generalized force the motion needs.
        mass: (MASS_ROW_SIZE,) CRBA entries (see :func:`mass_rows`).
        w_ext: (6,) external force f_ext_ned [N] and torque tau_ext_frd [N m].
        out: (TRUTH_SIZE,) m [kg], J_eta_eta (FRD, row-major), d_f [m/s^2] NED (eq. 2.50a),
            d_tau [N m] FRD (eq. 2.50b).
    """
    m = mass[0]
    j00, j01, j02, j11, j12, j22 = mass[1], mass[2], mass[3], mass[4], mass[5], mass[6]
    # J = T J_flu T: the couplings of axis 0 with the axes 1, 2 change sign
    j01, j02 = -j01, -j02
    x, y, z, w = q[3], q[4], q[5], q[6]
    n = math.sqrt(x * x + y * y + z * z + w * w)
    # R_ned_frd = T R_world_flu T (normalized quaternion)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R_ned_frd_of_quat(x / n, y / n, z / n, w / n)
    # classical acceleration of the origin, FLU -> FRD
    ax = a[0] + (v[4] * v[2] - v[5] * v[1])
    ay = -(a[1] + (v[5] * v[0] - v[3] * v[2]))
    az = -(a[2] + (v[3] * v[1] - v[4] * v[0]))
    fx, fy, fz = tau[0], -tau[1], -tau[2]  # the motion's force, FRD
    g = GRAVITY
    out[TRUTH_M] = m
    out[TRUTH_D_F] = (w_ext[0] - (r00 * fx + r01 * fy + r02 * fz)) / m + (
        r00 * ax + r01 * ay + r02 * az
    )
    out[TRUTH_D_F + 1] = (w_ext[1] - (r10 * fx + r11 * fy + r12 * fz)) / m + (
        r10 * ax + r11 * ay + r12 * az
    )
    out[TRUTH_D_F + 2] = (w_ext[2] - (r20 * fx + r21 * fy + r22 * fz)) / m + (
        r20 * ax + r21 * ay + r22 * az
    ) - g
    wx, wy, wz = v[3], -v[4], -v[5]  # omega_frd
    dx, dy, dz = a[3], -a[4], -a[5]  # omega_dot_frd
    jw0 = j00 * wx + j01 * wy + j02 * wz
    jw1 = j01 * wx + j11 * wy + j12 * wz
    jw2 = j02 * wx + j12 * wy + j22 * wz
    tq0 = (j00 * dx + j01 * dy + j02 * dz) + (wy * jw2 - wz * jw1)
    tq1 = (j01 * dx + j11 * dy + j12 * dz) + (wz * jw0 - wx * jw2)
    tq2 = (j02 * dx + j12 * dy + j22 * dz) + (wx * jw1 - wy * jw0)
    out[TRUTH_D_TAU] = tq0 - tau[3] + w_ext[3]  # - T tau[3:6] + tau_ext_frd
    out[TRUTH_D_TAU + 1] = tq1 + tau[4] + w_ext[4]
    out[TRUTH_D_TAU + 2] = tq2 + tau[5] + w_ext[5]
    out[TRUTH_J] = j00
    out[TRUTH_J + 1] = j01
    out[TRUTH_J + 2] = j02
    out[TRUTH_J + 3] = j01
    out[TRUTH_J + 4] = j11
    out[TRUTH_J + 5] = j12
    out[TRUTH_J + 6] = j02
    out[TRUTH_J + 7] = j12
    out[TRUTH_J + 8] = j22


@njit(cache=True)
def coupling_rows(Q, V, A, TAU, MASS, WEXT, TR, active):
    """:func:`coupling_row` over a batch: (K, ...) rows in, TR (K, TRUTH_SIZE) out."""
    for k in range(Q.shape[0]):
        if active[k]:
            coupling_row(Q[k], V[k], A[k], TAU[k], MASS[k], WEXT[k], TR[k])
