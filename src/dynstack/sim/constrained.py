"""The torque-driven check: do the commanded torques produce the commanded motion?

The controller returns (q̈, τ, f) satisfying, up to its solver's accuracy,

    A q̈ + b = Sᵀ τ + J6ᵀ w,    J6 q̈ = −J̇6 q̇ − kd v6 + kp e    (one block per contact),

with w the contact wrenches (interfaces.md, the sign of f flipped from the paper). This
module forgets q̈ and f and asks Pinocchio's own rigid-contact forward dynamics
(``pinocchio.constraintDynamics``, a 6D ``RigidConstraintModel`` at each contact frame,
LOCAL_WORLD_ALIGNED, the contact's kp/kd as Pinocchio's Baumgarte corrector) what the
robot does under τ alone. When the contact models agree, the accelerations agree:
:func:`torque_check` is then ~0 (1e-12 relative on Talos).

Two differences between the models are second order and vanish at a contact at rest
(v6 = 0, e = 0), as in the scenarios, whose integrator projects v on J6 v = 0:

* Pinocchio constrains the *spatial* acceleration of the frame, the controller the
  *classical* one; their linear parts differ by ω × v (zero when the contact is still);
* Pinocchio's kp-corrector uses the error log6(placement⁻¹ reference), the controller
  (p_ref − p, log3(R_ref Rᵀ)); they agree to first order in the error.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

#: Proximal settings of ``constraintDynamics``: ``mu = 0`` is the exact KKT solve
#: (one Cholesky of J A⁻¹ Jᵀ); the contacts of a humanoid's limbs are independent.
PROXIMAL_ACCURACY = 1e-12
PROXIMAL_MU = 0.0
PROXIMAL_MAX_ITER = 10


class ConstrainedDynamics:
    """Rigid-contact forward dynamics of ``robot`` from joint torques (Pinocchio).

    Holds its own ``pin.Data``: calling it leaves the Robot's cache untouched.
    The constraint models are rebuilt only when the contact set changes.
    """

    def __init__(self, robot, mu: float = PROXIMAL_MU, accuracy: float = PROXIMAL_ACCURACY,
                 max_iter: int = PROXIMAL_MAX_ITER):
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        self.settings = pin.ProximalSettings(accuracy, mu, max_iter)
        self._key = None
        self._models = self._datas = None
        self._names: list[str] = []

    def _constraints(self, contacts):
        key = tuple(
            (c.name, c.frame, c.kp, c.kd,
             None if c.reference is None else c.reference.homogeneous.tobytes())
            for c in contacts
        )
        if key == self._key:
            return self._models, self._datas
        model = self.model
        models = pin.StdVec_RigidConstraintModel()
        datas = pin.StdVec_RigidConstraintData()
        for contact in contacts:
            if not model.existFrame(contact.frame):
                raise ValueError(f"contact {contact.name!r}: no frame {contact.frame!r} "
                                 f"in {self.robot.name}")
            frame = model.frames[model.getFrameId(contact.frame)]
            # The reference only matters to the kp-corrector; without one, hold where it is.
            reference = contact.reference if contact.reference is not None else pin.SE3.Identity()
            constraint = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D, model, frame.parentJoint, frame.placement,
                0, reference, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            constraint.name = contact.name
            corrector = constraint.m_baumgarte_parameters
            corrector.Kp = float(contact.kp) if contact.reference is not None else 0.0
            corrector.Kd = float(contact.kd)
            models.append(constraint)
            datas.append(constraint.createData())
        pin.initConstraintDynamics(model, self.data, models, datas)
        self._key, self._models, self._datas = key, models, datas
        self._names = [c.name for c in contacts]
        return models, datas

    def joint_torques(self, tau) -> np.ndarray:
        """(nv,) generalized forces Sᵀ τ of the (na,) actuated torques."""
        tau = np.asarray(tau, dtype=float)
        robot = self.robot
        if tau.shape != (robot.na,):
            raise ValueError(f"tau has shape {tau.shape}, expected ({robot.na},) for {robot.name}")
        full = np.zeros(robot.nv)
        full[robot.nv - robot.na:] = tau
        return full

    def accelerations(self, q, v, tau, contacts) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """q̈ under the (na,) torques ``tau`` with ``contacts`` rigid, and the contact wrenches.

        Returns:
            (q̈ (nv,), dict contact name -> (6,) wrench (force, moment) applied on the robot
            at the contact frame origin, world axes — the convention of ``Command.wrenches``).
        """
        robot = self.robot
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.shape != (robot.nq,):
            raise ValueError(f"q has shape {q.shape}, expected ({robot.nq},) for {robot.name}")
        if v.shape != (robot.nv,):
            raise ValueError(f"v has shape {v.shape}, expected ({robot.nv},) for {robot.name}")
        generalized = self.joint_torques(tau)
        contacts = list(contacts)
        if not contacts:
            return pin.aba(self.model, self.data, q, v, generalized), {}
        models, datas = self._constraints(contacts)
        qdd = pin.constraintDynamics(self.model, self.data, q, v, generalized, models, datas,
                                     self.settings)
        wrenches = {name: np.array(d.contact_force.vector) for name, d in zip(self._names, datas)}
        return np.array(qdd), wrenches

    def check(self, q, v, tau, contacts, qdd_commanded) -> float:
        """‖q̈(τ) − q̈_commanded‖ (see :func:`torque_check`)."""
        qdd, _ = self.accelerations(q, v, tau, contacts)
        return float(np.linalg.norm(qdd - np.asarray(qdd_commanded, dtype=float)))


def torque_check(robot, q, v, tau, contacts, qdd_commanded) -> float:
    """‖q̈(τ) − q̈_cmd‖: the accelerations the torques produce with ``contacts`` rigid
    (Pinocchio's ``constraintDynamics``) against the commanded ones.

    ~0 when the controller's dynamics and contact rows hold. For a loop, build one
    :class:`ConstrainedDynamics` and call its ``check`` (it caches the constraint models).
    """
    return ConstrainedDynamics(robot).check(q, v, tau, contacts, qdd_commanded)


def run_with_torque_check(scenario, progress=None):
    """``scenario.run(progress)`` with the column ``torque_check`` (N,) in the log.

    Each cycle, before the row is recorded, the commanded τ is fed to
    :class:`ConstrainedDynamics` with the controller's active contacts and the result
    compared with the commanded q̈. The scenario's own loop is used unchanged, with one
    more column hook (``Scenario.column_hooks``) for the duration of the run.
    """
    dynamics = ConstrainedDynamics(scenario.robot)

    def torque_check_column(t, q, v, command):
        contacts = scenario.controller.contacts.values()
        return {"torque_check": dynamics.check(q, v, command.tau, contacts, command.qdd)}

    scenario.column_hooks.append(torque_check_column)
    try:
        return scenario.run(progress=progress)
    finally:
        scenario.column_hooks.remove(torque_check_column)
