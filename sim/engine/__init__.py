"""The batch-first engine: one closed loop that steps K vehicles in lockstep (issue 12).

Modules, lowest first:

- ``status``: ``RunStatus``, and the ``STOP`` flag the loop polls between steps;
- ``lie``: configuration layouts (free flyer, Euclidean, continuous joints, rotation
  matrix) with the compiled ``integrate`` and RKMK chart rate;
- ``integrators``: the one RK4 (RKMK4) and the semi-implicit Euler, as row kernels;
- ``recorder``: the preallocated (n_out, K, width) recording;
- ``loop``: ``run_loop(system, timing)``, the only time-stepping loop;
- ``providers``: references, mixer and motor lag, disturbances as batch rows;
- ``laws``: the controllers of a batch (compiled ``KernelController`` laws, or plain
  ``Controller`` objects vehicle by vehicle) and the arm's joint controllers;
- ``multibody``: the Pinocchio plant (model groups on ``pin.ModelPool``, WORLD ABA,
  ground truth, payload groups, end-effector kinematics) and its stage kernels;
- ``closed_loop``: K UAMs in closed loop on it (the system ``run_loop`` steps);
- ``rigid``: the rigid-body plant of the Ch. 4-5 proofs and its closed loop;
- ``batch``: ``run_batch(configs) -> BatchResult``, sub-batches and chunks.

The plant protocol (what a loop asks of a plant): ``nq``, ``nv``, ``n_arm``; the
compiled ``integrate`` and ``chart_rate`` of its layout; ``accel`` (here the stage
kernel's generalized force plus ABA, or eq. 2.50); ``truth``.
"""

from sim.engine.batch import BatchResult, CaseResult, run_batch, run_cases
from sim.engine.rigid import RigidCase, run_rigid, run_rigid_batch
from sim.engine.status import STOP, RunStatus

__all__ = [
    "run_batch",
    "run_cases",
    "BatchResult",
    "CaseResult",
    "RigidCase",
    "run_rigid",
    "run_rigid_batch",
    "RunStatus",
    "STOP",
]
