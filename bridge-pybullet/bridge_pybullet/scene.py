"""The PyBullet scene: the same hand URDF, object, servos and tactile sensing as rapier's
(`sim-rapier/src/scene.rs`), from the scenario `inhand scene --json` prints.

Equivalences with rapier, and where the engines differ:
- Servos: rapier's force-based motor is the spring-damper tau = K (q* - q) - D q', at most
  `max_torque`. PyBullet's POSITION_CONTROL is a velocity constraint, v = kp (q* - q) / dt
  + kd (0 - q'), solved with at most `force`. With kd = 1 and kp = dt K / D a free joint moves
  as rapier's overdamped one (q' = K/D (q* - q)), and with force = min(max_torque,
  K |q* - q| + D |q'|), recomputed every step, a blocked joint presses as the spring does
  and a moving one is braked as the damper does.
- Friction: rapier takes the smaller coefficient of a contact's two colliders, Bullet their
  product; the hand's links get 1 and the object min(its own, the hand's).
- Collision filtering: each finger collides with the object and the other fingers, never with
  itself or the palm (their capsules overlap at the joints), as in rapier.
- Tactile: the touching contacts (normal force > 0) of each distal link with the object, force
  summed, location force-weighted, in the palm frame (`tactile.py`, shared with MuJoCo).
- Solver: Bullet's own, with substeps (SUBSTEPS below); rapier's settings are its own.
"""

import os
import tempfile

import pybullet as pb

from . import frames
from .tactile import Fingertips, collision_bit

# Bullet's multibody solver (PGS) is not stable for a 30 g object squeezed at 2 N in 1 ms
# steps: the grasp chatters and blows up within 0.1 s of release at 8 or even 50 iterations
# (measured). Three substeps of a third of the control step, 15 iterations each, hold it
# (2 × 20 holds the default episodes too, with larger errors under noise; 4 × 20 is slower).
# The control period (one command, one state) stays the scenario's step.
SUBSTEPS = 3
SOLVER_ITERATIONS = 15

PALM_GROUP = 1
OBJECT_GROUP = 1 << 5
ALL_GROUPS = (1 << 6) - 1
FINGER_PREFIXES = ("th", "ff", "mf", "rf")


def finger_group(finger):
    return 1 << (finger + 1)


class SceneError(Exception):
    pass


class Scene:
    """One hand, one object, one PyBullet physics client (DIRECT: no GUI, no server)."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.client = pb.connect(pb.DIRECT)
        c = self.client
        self.step_s = scenario["step_s"]
        self.total_force = scenario["force_reading"] == "total"
        pb.setTimeStep(self.step_s, physicsClientId=c)
        pb.setGravity(*scenario["gravity_m_s2"], physicsClientId=c)
        pb.setPhysicsEngineParameter(
            numSolverIterations=SOLVER_ITERATIONS, deterministicOverlappingPairs=1,
            numSubSteps=SUBSTEPS, physicsClientId=c
        )
        palm = scenario["palm_in_world"]
        self.palm_position = tuple(palm["position_m"])
        self.palm_orientation = tuple(palm["orientation_xyzw"])
        self.world_to_palm = pb.invertTransform(self.palm_position, self.palm_orientation)
        self._load_hand()
        self._load_object()
        servo = scenario["servo"]
        self.stiffness = servo["stiffness_nm_per_rad"]
        self.max_torque = servo["max_torque_nm"]
        self.damping = servo["damping_nms_per_rad"]
        # The free joint's speed per radian of error, as rapier's overdamped servo: K / D (the
        # servo's dt is the substep's).
        substep_s = self.step_s / max(SUBSTEPS, 1)
        self.position_gain = substep_s * servo["stiffness_nm_per_rad"] / servo["damping_nms_per_rad"]
        # What every step's servo call takes that never changes, made once.
        self._zero_velocities = [0.0] * frames.JOINTS
        self._position_gains = [self.position_gain] * frames.JOINTS
        self._velocity_gains = [1.0] * frames.JOINTS
        # The joints' (angle, velocity, …) as sensing last read them after a step: the next
        # step's servos need the very same (nothing moves in between), so it is read once.
        self._joint_states = None
        self.targets = list(scenario["initial_joint_angles_rad"])
        for k, q in zip(self.joints, self.targets):
            pb.resetJointState(self.hand, k, q, 0.0, physicsClientId=c)
        self.fixed_constraint = None
        self.set_object_fixed(True)

    def _load_hand(self):
        c = self.client
        # loadURDF reads a file: write the scenario's URDF text (the repository's model) to one.
        with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
            f.write(self.scenario["hand_urdf"])
            path = f.name
        try:
            self.hand = pb.loadURDF(
                path,
                self.palm_position,
                self.palm_orientation,
                useFixedBase=True,
                flags=pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=c,
            )
        except pb.error as e:
            raise SceneError(f"PyBullet could not load the hand URDF: {e}") from e
        finally:
            os.unlink(path)
        index_of_joint = {}
        self.link_finger = {-1: None}
        self.tip_link = {}
        for k in range(pb.getNumJoints(self.hand, physicsClientId=c)):
            info = pb.getJointInfo(self.hand, k, physicsClientId=c)
            joint, link = info[1].decode(), info[12].decode()
            index_of_joint[joint] = k
            finger = next((f for f, p in enumerate(FINGER_PREFIXES) if link.startswith(p)), None)
            self.link_finger[k] = finger
            if finger is not None and link.endswith("distal"):
                self.tip_link[k] = finger
        missing = [n for n in self.scenario["joint_names"] if n not in index_of_joint]
        if missing or len(self.tip_link) != frames.FINGERS:
            raise SceneError(f"hand URDF: joints {missing} or a fingertip link missing")
        self.joints = [index_of_joint[n] for n in self.scenario["joint_names"]]
        for link, finger in self.link_finger.items():
            if finger is None:
                group, mask = PALM_GROUP, OBJECT_GROUP
            else:
                group = finger_group(finger)
                mask = ALL_GROUPS & ~group & ~PALM_GROUP
            pb.setCollisionFilterGroupMask(self.hand, link, group, mask, physicsClientId=c)
            # Nothing sleeps (as in rapier): a sleeping finger ignores its servo's new targets.
            pb.changeDynamics(
                self.hand, link, lateralFriction=1.0, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=c,
            )
        # Every joint comes with a velocity motor holding it still: off, the servos replace it.
        pb.setJointMotorControlArray(
            self.hand, self.joints, pb.VELOCITY_CONTROL, forces=[0.0] * frames.JOINTS, physicsClientId=c
        )

    def _load_object(self):
        c = self.client
        spec = self.scenario["object"]
        shape = spec["shape"]
        kind = shape["shape"]
        if kind == "sphere":
            collision = pb.createCollisionShape(pb.GEOM_SPHERE, radius=shape["radius_m"], physicsClientId=c)
        elif kind == "cylinder":
            collision = pb.createCollisionShape(
                pb.GEOM_CYLINDER, radius=shape["radius_m"], height=shape["height_m"], physicsClientId=c
            )
        elif kind == "capsule":
            collision = pb.createCollisionShape(
                pb.GEOM_CAPSULE, radius=shape["radius_m"], height=shape["height_m"], physicsClientId=c
            )
        elif kind == "box":
            half = [s / 2 for s in shape["size_m"]]
            collision = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        else:
            raise SceneError(f"object shape {kind!r} is not one the bridge knows")
        pose = self.scenario["object_pose_world"]
        self.object_start = (tuple(pose["position_m"]), tuple(pose["orientation_xyzw"]))
        self.object = pb.createMultiBody(
            baseMass=spec["mass_kg"],
            baseCollisionShapeIndex=collision,
            basePosition=self.object_start[0],
            baseOrientation=self.object_start[1],
            physicsClientId=c,
        )
        pb.setCollisionFilterGroupMask(self.object, -1, OBJECT_GROUP, ALL_GROUPS, physicsClientId=c)
        friction = min(spec["friction"], self.scenario["finger_friction"])
        pb.changeDynamics(
            self.object, -1, lateralFriction=friction, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=c,
        )

    def set_object_fixed(self, fixed):
        """Fixes the object where it started (the grasp phase) or frees it."""
        c = self.client
        if fixed and self.fixed_constraint is None:
            self.fixed_constraint = pb.createConstraint(
                self.object, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                self.object_start[0], childFrameOrientation=self.object_start[1], physicsClientId=c,
            )
            pb.changeConstraint(self.fixed_constraint, maxForce=1000.0, physicsClientId=c)
        elif not fixed and self.fixed_constraint is not None:
            pb.removeConstraint(self.fixed_constraint, physicsClientId=c)
            self.fixed_constraint = None

    @property
    def object_fixed(self):
        return self.fixed_constraint is not None

    def object_position(self):
        return list(pb.getBasePositionAndOrientation(self.object, physicsClientId=self.client)[0])

    def command(self, targets):
        self.targets = list(targets)

    def physics_step(self):
        pb.stepSimulation(physicsClientId=self.client)
        self._joint_states = None

    def step(self):
        """Applies the servos for the current targets and advances one step."""
        self.apply_servos()
        self.physics_step()

    def apply_servos(self):
        """Sets every joint's servo for the current targets (see the module's notes)."""
        c = self.client
        states = self._read_joint_states()
        # The torque rapier's spring-damper would apply here, as the velocity servo's limit.
        forces = [
            min(self.max_torque, self.stiffness * abs(t - s[0]) + self.damping * abs(s[1]))
            for t, s in zip(self.targets, states)
        ]
        pb.setJointMotorControlArray(
            self.hand,
            self.joints,
            pb.POSITION_CONTROL,
            targetPositions=self.targets,
            targetVelocities=self._zero_velocities,
            positionGains=self._position_gains,
            velocityGains=self._velocity_gains,
            forces=forces,
            physicsClientId=c,
        )

    def _read_joint_states(self):
        if self._joint_states is None:
            self._joint_states = pb.getJointStates(self.hand, self.joints, physicsClientId=self.client)
        return self._joint_states

    def joint_angles(self):
        return [s[0] for s in self._read_joint_states()]

    def to_palm(self, point):
        return pb.multiplyTransforms(*self.world_to_palm, point, (0, 0, 0, 1))[0]

    def sense(self, state, truth):
        """Fills a SimState's joints, fingertips and object pose and a GroundTruth's body, from
        the contacts the last step's solver pushed on."""
        c = self.client
        position, orientation = pb.getBasePositionAndOrientation(self.object, physicsClientId=c)
        inverse_rotation = pb.invertTransform((0, 0, 0), orientation)[1]
        tips = Fingertips(self.total_force)
        non_tip = 0
        for contact in pb.getContactPoints(self.hand, self.object, physicsClientId=c):
            force = contact[9]
            if force <= 0.0:
                continue  # a speculative contact: no touch
            link = contact[3]
            finger = self.tip_link.get(link)
            if finger is None:
                if self.link_finger.get(link) is not None:
                    non_tip |= 1 << self.link_finger[link]
                continue
            # Midway between the two bodies' points; the normal on the object points at the hand.
            a, b = contact[5], contact[6]
            # contact[10] and contact[12]: the two lateral friction forces.
            friction = (contact[10], contact[12])
            tips.add(finger, force, [0.5 * (a[k] + b[k]) for k in range(3)], contact[7], friction)
        collisions = 0
        for contact in pb.getContactPoints(self.hand, self.hand, physicsClientId=c):
            if contact[9] > 0.0:
                collisions |= collision_bit(self.link_finger.get(contact[3]), self.link_finger.get(contact[4]))

        def to_object(normal):
            return pb.multiplyTransforms((0, 0, 0), inverse_rotation, normal, (0, 0, 0, 1))[0]

        tips.write(state, truth, self.to_palm, to_object)
        state.joint_angles_rad[:] = self.joint_angles()
        palm_position, palm_orientation = pb.multiplyTransforms(*self.world_to_palm, position, orientation)
        state.object_pose_palm.position_m[:] = palm_position
        state.object_pose_palm.orientation_xyzw[:] = palm_orientation
        linear, angular = pb.getBaseVelocity(self.object, physicsClientId=c)
        truth.object_pose_world.position_m[:] = position
        truth.object_pose_world.orientation_xyzw[:] = orientation
        truth.object_linear_velocity_m_s[:] = linear
        truth.object_angular_velocity_rad_s[:] = angular
        truth.finger_collisions = collisions
        truth.non_tip_object_contacts = non_tip
        truth.object_fixed = int(self.object_fixed)

    def close(self):
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None
