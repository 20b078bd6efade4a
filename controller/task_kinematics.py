"""Task values x_i = f_i(xi), Jacobians J_i (eq. 5-6) and their rates J_i_dot: the compiled description
of a stack of tasks.

The kinematics themselves are in C (``controller/core/task_kinematics.c``): one short function per kind
of task and quantity, run over the whole stack by ``uvms_controller_task_stack``, which gives x,
J_q^aug (eq. 7) and its rate J_q^aug_dot from the motion terms. Rates are exact time derivatives along
xi_dot = T(xi) zeta (eq. 1a), by the product rule: link rotations move as R_dot = omega^ R (omega in
world axes), body Jacobians as Jd, M as M_dot = C + C^T. Velocities of orientation tasks are world
angular velocities.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

CG_MOMENTUM, FRAME_POSE, FRAME_POSITION, LINK_POINTING, JOINT_ANGLES = 0, 1, 2, 3, 4  # UVMS_TASK_* of controller.h
KIND_CODES = {"cg-momentum": CG_MOMENTUM, "frame-pose": FRAME_POSE, "frame-position": FRAME_POSITION,
              "link-pointing": LINK_POINTING, "joint-angles": JOINT_ANGLES}


class TaskArrays(NamedTuple):
    """A stack of q tasks as arrays: what the compiled controller takes (built by ``tasks.task_arrays``)."""

    code: np.ndarray  # (q,) int64, KIND_CODES
    link: np.ndarray  # (q,) int64, the link a frame task is fixed to
    point: np.ndarray  # (q, 3) the frame's origin, link coordinates
    rotation: np.ndarray  # (q, 3, 3) the frame's axes, link coordinates (link_R_frame)
    joints: np.ndarray  # (q, max m_i) int64, the joints of a joint-angles task
    offset: np.ndarray  # (q + 1,) int64, first row of each task in task-velocity vectors
    value_offset: np.ndarray  # (q + 1,) int64, first entry of each task's value in x
