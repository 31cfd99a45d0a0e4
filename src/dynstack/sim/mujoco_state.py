"""Pinocchio's (q, v) and MuJoCo's (qpos, qvel) of the same tree, joint by joint.

Every joint of the Pinocchio model (but the universe) has a MuJoCo joint of the same
name; each pair maps by its kind:

===============================  =====================  ===================================
Pinocchio joint                  MuJoCo joint           q ↔ qpos,  v ↔ qvel
===============================  =====================  ===================================
revolute, prismatic (nq = nv=1)  hinge, slide           the same number
unbounded revolute (continuous:  hinge                  (cos θ, sin θ) ↔ θ = atan2(sin, cos);
RUBX/RUBY/RUBZ, unaligned)                              the same rate
spherical                        ball                   quaternion (x, y, z, w) ↔ (w, x, y, z);
                                                        angular velocity, local axes, both
free flyer (the root)            free                   position; quaternion as above;
                                                        v = (linear velocity of the origin,
                                                        LOCAL axes; angular velocity, LOCAL)
                                                        ↔ (linear, WORLD axes; angular, LOCAL)
===============================  =====================  ===================================

so that qvel = T(q) v with T the identity but on the free flyer's linear block (its
rotation R). Other kinds of joints raise ValueError.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

_SCALAR = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
           "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_UNBOUNDED = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
              "JointModelRevoluteUnboundedUnaligned"}
_SPHERICAL = {"JointModelSpherical"}
_FREE = {"JointModelFreeFlyer"}
#: Pinocchio kind -> the MuJoCo joint type names it maps to.
MUJOCO_TYPES = {**{k: ("hinge", "slide") for k in _SCALAR}, **{k: ("hinge",) for k in _UNBOUNDED},
                **{k: ("ball",) for k in _SPHERICAL}, **{k: ("free",) for k in _FREE}}


def joint_kind(model: pin.Model, joint_id: int) -> str:
    """The short name of Pinocchio joint ``joint_id`` (ValueError when no MuJoCo joint
    maps to it: module docstring)."""
    kind = model.joints[joint_id].shortname()
    if kind not in MUJOCO_TYPES:
        raise ValueError(f"joint {model.names[joint_id]!r} is a {kind}; the MuJoCo state map "
                         f"supports {', '.join(sorted(MUJOCO_TYPES))}")
    if kind in _FREE and model.parents[joint_id] != 0:
        raise ValueError(f"free-flyer joint {model.names[joint_id]!r} must hang from the "
                         "universe (MuJoCo has free joints only on root bodies)")
    return kind


class StateMap:
    """The maps between Pinocchio's ``model`` and MuJoCo's ``mj_model`` states
    (module docstring), matched by joint name.

    Raises ValueError naming the joint when a Pinocchio joint has no MuJoCo joint of
    that name, of a mapped type (:data:`MUJOCO_TYPES`), or when MuJoCo has more dofs.
    """

    def __init__(self, model: pin.Model, mj_model) -> None:
        import mujoco

        type_names = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge",
                      int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
                      int(mujoco.mjtJoint.mjJNT_BALL): "ball",
                      int(mujoco.mjtJoint.mjJNT_FREE): "free"}
        self.nq, self.nv = model.nq, model.nv
        self.mj_nq, self.mj_nv = mj_model.nq, mj_model.nv
        for j in range(1, model.njoints):
            joint_kind(model, j)
        if mj_model.nv != model.nv:
            raise ValueError(f"MuJoCo's model has {mj_model.nv} dofs, Pinocchio's {model.nv}")
        scalar_q, unbounded_q, ball_q = [], [], []  # (pinocchio idx_q, mujoco qposadr)
        v_pin, v_mj = [], []
        self.free = None  # (pinocchio idx_q, idx_v, mujoco qposadr, dofadr)
        for j in range(1, model.njoints):
            name, kind = model.names[j], joint_kind(model, j)
            try:
                mj_joint = mj_model.joint(name)
            except KeyError:
                raise ValueError(f"joint {name!r} of the Pinocchio model is not in the MuJoCo "
                                 "model") from None
            mj_type = type_names.get(int(mj_model.jnt_type[mj_joint.id]), "?")
            if mj_type not in MUJOCO_TYPES[kind]:
                raise ValueError(f"joint {name!r} is a {kind} in Pinocchio but a {mj_type} "
                                 f"joint in MuJoCo (expected {' or '.join(MUJOCO_TYPES[kind])})")
            iq, iv = model.joints[j].idx_q, model.joints[j].idx_v
            aq, av = int(mj_model.jnt_qposadr[mj_joint.id]), int(mj_model.jnt_dofadr[mj_joint.id])
            if kind in _FREE:
                self.free = (iq, iv, aq, av)
                v_pin += [iv + 3, iv + 4, iv + 5]
                v_mj += [av + 3, av + 4, av + 5]
                continue
            (scalar_q if kind in _SCALAR else unbounded_q if kind in _UNBOUNDED
             else ball_q).append((iq, aq))
            nv = model.joints[j].nv
            v_pin += list(range(iv, iv + nv))
            v_mj += list(range(av, av + nv))
        self._scalar, self._unbounded = _index_pairs(scalar_q), _index_pairs(unbounded_q)
        self._ball = _index_pairs(ball_q)
        self.v_pin, self.v_mj = np.array(v_pin, dtype=np.int64), np.array(v_mj, dtype=np.int64)

    def to_pinocchio(self, qpos, qvel) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of Pinocchio from MuJoCo's (qpos, qvel)."""
        qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
        q, v = np.empty(self.nq), np.empty(self.nv)
        (pq, mq), (uq, mu), (bq, mb) = self._scalar, self._unbounded, self._ball
        q[pq] = qpos[mq]
        q[uq], q[uq + 1] = np.cos(qpos[mu]), np.sin(qpos[mu])
        for k in range(3):
            q[bq + k] = qpos[mb + 1 + k]
        q[bq + 3] = qpos[mb]
        v[self.v_pin] = qvel[self.v_mj]
        if self.free is not None:
            iq, iv, aq, av = self.free
            q[iq : iq + 3] = qpos[aq : aq + 3]
            w, x, y, z = qpos[aq + 3 : aq + 7]
            q[iq + 3 : iq + 7] = (x, y, z, w)
            v[iv : iv + 3] = self._base_rotation(q).T @ qvel[av : av + 3]
        return q, v

    def from_pinocchio(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's (qpos, qvel) from Pinocchio's (q, v) (a MuJoCo hinge angle of an
        unbounded joint in (−π, π])."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        qpos, qvel = np.zeros(self.mj_nq), np.zeros(self.mj_nv)
        (pq, mq), (uq, mu), (bq, mb) = self._scalar, self._unbounded, self._ball
        qpos[mq] = q[pq]
        qpos[mu] = np.arctan2(q[uq + 1], q[uq])
        qpos[mb] = q[bq + 3]
        for k in range(3):
            qpos[mb + 1 + k] = q[bq + k]
        qvel[self.v_mj] = v[self.v_pin]
        if self.free is not None:
            iq, iv, aq, av = self.free
            qpos[aq : aq + 3] = q[iq : iq + 3]
            x, y, z, w = q[iq + 3 : iq + 7]
            qpos[aq + 3 : aq + 7] = (w, x, y, z)
            qvel[av : av + 3] = self._base_rotation(q) @ v[iv : iv + 3]
        return qpos, qvel

    def velocity_map(self, q) -> np.ndarray:
        """T(q) (mj_nv, nv) with qvel = T v."""
        T = np.zeros((self.mj_nv, self.nv))
        T[self.v_mj, self.v_pin] = 1.0
        if self.free is not None:
            _, iv, _, av = self.free
            T[av : av + 3, iv : iv + 3] = self._base_rotation(q)
        return T

    def velocity_map_drift(self, q, v) -> np.ndarray:
        """Ṫ(q, v) v (mj_nv,): qacc = T q̈ + Ṫ v; only the free flyer's block moves,
        d/dt (R v_lin) − R d/dt v_lin = R (ω × v_lin)."""
        drift = np.zeros(self.mj_nv)
        if self.free is not None:
            _, iv, _, av = self.free
            v = np.asarray(v, dtype=float)
            drift[av : av + 3] = self._base_rotation(q) @ np.cross(v[iv + 3 : iv + 6],
                                                                    v[iv : iv + 3])
        return drift

    def _base_rotation(self, q) -> np.ndarray:
        iq = self.free[0]
        x, y, z, w = q[iq + 3 : iq + 7]
        return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def _index_pairs(rows) -> np.ndarray:
    """(2, n) int64: the (Pinocchio, MuJoCo) index pairs ``rows`` as two index rows."""
    return np.array(rows, dtype=np.int64).reshape(-1, 2).T
