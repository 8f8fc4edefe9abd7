"""The MuJoCo scene: the same hand URDF, object, servos and tactile sensing as rapier's
(`sim-rapier/src/scene.rs`) and the PyBullet scene's, from the scenario `inhand scene --json`
prints.

What the URDF needed, and where MuJoCo is set as rapier:
- The URDF gets a `<mujoco><compiler discardvisual="true" fusestatic="false"
  angle="radian"/></mujoco>` element: no visual geoms, the palm kept as a body of its own (it
  is placed at the scenario's palm pose), angles in radians as URDF has them. MuJoCo reads the URDF's capsules, joints, limits and inertias as
  they are. The URDF's joint damping (0.05) is set to 0: rapier's URDF loader ignores it, and
  the servo's damper is the only damping there.
- Servos: rapier's force-based motor, tau = K (q* - q) - D q' clamped at `max_torque`, is
  exactly a MuJoCo `general` actuator with gain K and affine bias (0, -K, -D), force-limited.
  The `implicitfast` integrator takes the damper implicitly: the fingers' links weigh grams,
  and D / I is far beyond what an explicit 1 ms step can hold.
- Friction: rapier's rule, the smaller coefficient of the two. MuJoCo 3 mixes by the larger,
  unless one geom has the higher `priority`: the object's does, and carries the smaller of its
  own and the fingers' friction; finger against finger is the finger friction either way.
  Sliding friction only (condim 3): rapier has no torsional or rolling friction.
- Collision filtering: each finger collides with the object and the other fingers, never with
  itself or the palm (`<exclude>` of those body pairs), as in rapier.
- The object is held where it started through the grasp by a weld to the world, switched off
  at release (rapier makes the body fixed, then dynamic). The weld is a soft constraint: it
  gives 0.1 mm under the 50 N of all fingers pressing at full torque, microns under the
  grasp's 4 N. (Putting the pose back at the start after every grasp step instead, exactly
  as rapier's fixed body, changed the state at release by microns and lost the cylinder's
  figure eight: that episode is at the edge of what the grasp holds, see docs/results.md.)
- Tactile: the touching contacts (in the solver, normal force > 0 from `mj_contactForce`) of
  each distal link with the object (`tactile.py`, as the other engines).
- Solver, step and contact softness: see SUBSTEPS, CONTACT_SOLREF and CONTACT_SOLIMP.
- Arithmetic: every frame conversion is one of MuJoCo's own functions (mju_sub3,
  mju_mulMatTVec3, mju_mulQuat, mju_rotVecQuat) and the tactile sums are plain float
  arithmetic in a fixed order, so that the Rust host (services/sim-mujoco), which does the
  same, reports the same bits.
"""

import mujoco
import numpy as np

from . import frames
from .tactile import Fingertips, collision_bit

# One MuJoCo step per control step (1 ms), Newton's solver, elliptic friction cones (pyramidal
# with the scenario's friction_cone).
SUBSTEPS = 1
# Contacts: MuJoCo's contacts are springs whose time constant may not go below two timesteps;
# 2 ms, critically damped, is the stiffest the 1 ms step allows. Impedance 0.95-0.99 over 1 mm
# of penetration (stiffer than MuJoCo's default 0.9-0.95, so a squeezed object sinks less).
# Measured against rapier with `inhand crossval --engines rapier,mujoco` (docs/results.md):
# softer contacts (3-4 ms) make the grip slip and rise, and substeps with stiffer contacts
# drift off rapier (2 x 0.5 ms, 1 ms contacts) or lose the cylinder's grasp (4 x 0.25 ms,
# 0.5 ms contacts); this setting keeps every rapier-MuJoCo trajectory difference under 0.1
# of the motion's scale.
CONTACT_SOLREF = (0.002, 1.0)
CONTACT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
# The grasp phase's weld, as stiff as the step allows.
WELD_SOLREF = (0.002, 1.0)

FINGER_PREFIXES = ("th", "ff", "mf", "rf")
MUJOCO_COMPILER = '<mujoco><compiler discardvisual="true" fusestatic="false" angle="radian"/></mujoco>'


class SceneError(Exception):
    pass


def wxyz(xyzw):
    x, y, z, w = xyzw
    return [w, x, y, z]


def finger_of(body_name):
    return next((f for f, p in enumerate(FINGER_PREFIXES) if body_name.startswith(p)), None)


def hand_urdf_for_mujoco(urdf):
    """The hand's URDF with the `<mujoco>` element MuJoCo's importer reads."""
    at = urdf.find("<robot")
    if at < 0:
        raise SceneError("hand URDF: no <robot> element")
    end = urdf.find(">", at) + 1
    return urdf[:end] + "\n  " + MUJOCO_COMPILER + urdf[end:]


def object_geom(body, spec, finger_friction):
    """The object's collision shape, its mass and friction, on `body`."""
    shape = spec["shape"]
    kind = shape["shape"]
    if kind == "sphere":
        geom_type, size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape["radius_m"], 0, 0]
    elif kind == "cylinder":
        geom_type, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [shape["radius_m"], shape["height_m"] / 2, 0]
    elif kind == "capsule":
        # As rapier's capsule_z: `height_m` is the segment between the two centres.
        geom_type, size = mujoco.mjtGeom.mjGEOM_CAPSULE, [shape["radius_m"], shape["height_m"] / 2, 0]
    elif kind == "box":
        geom_type, size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2 for s in shape["size_m"]]
    else:
        raise SceneError(f"object shape {kind!r} is not one the bridge knows")
    return body.add_geom(
        name="object", type=geom_type, size=size, mass=spec["mass_kg"],
        friction=[min(spec["friction"], finger_friction), 0.0, 0.0], priority=1,
        condim=3, solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP,
    )


class Scene:
    """One hand, one object, one MuJoCo model and its data."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.step_s = scenario["step_s"]
        self.total_force = scenario["force_reading"] == "total"
        spec = self._spec(scenario)
        try:
            self.model = spec.compile()
        except Exception as e:  # noqa: BLE001 - MuJoCo raises plain ValueErrors on bad models
            raise SceneError(f"MuJoCo could not compile the scene: {e}") from e
        self.data = mujoco.MjData(self.model)
        m = self.model
        name = lambda kind, i: mujoco.mj_id2name(m, kind, i)  # noqa: E731
        joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in scenario["joint_names"]]
        self.qpos_of_joints = np.array([m.jnt_qposadr[j] for j in joint_ids])
        object_joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object")
        self.object_qpos = m.jnt_qposadr[object_joint]
        self.object_dof = m.jnt_dofadr[object_joint]
        self.object_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object")
        # Each geom's finger (None: the palm), and the fingertips' geoms.
        self.geom_finger = [finger_of(name(mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "") for g in range(m.ngeom)]
        self.tip_geom = {
            g: self.geom_finger[g] for g in range(m.ngeom)
            if (name(mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "").endswith("distal")
        }
        palm = scenario["palm_in_world"]
        self.palm_position = np.array(palm["position_m"])
        self.palm_rotation = np.zeros(9)
        mujoco.mju_quat2Mat(self.palm_rotation, np.array(wxyz(palm["orientation_xyzw"])))
        self.palm_quat_inverse = np.zeros(4)
        mujoco.mju_negQuat(self.palm_quat_inverse, np.array(wxyz(palm["orientation_xyzw"])))
        # Scratch arrays for the per-step conversions (MuJoCo's functions write into them).
        self._force = np.zeros(6)
        self._quat = np.zeros(4)
        self._inverse = np.zeros(4)
        self._vector = np.zeros(3)
        self._offset = np.zeros(3)
        self.targets = list(scenario["initial_joint_angles_rad"])
        self.data.qpos[self.qpos_of_joints] = self.targets
        self.data.ctrl[:] = self.targets
        mujoco.mj_forward(m, self.data)
        self.set_object_fixed(True)

    def _spec(self, scenario):
        try:
            spec = mujoco.MjSpec.from_string(hand_urdf_for_mujoco(scenario["hand_urdf"]))
        except Exception as e:  # noqa: BLE001
            raise SceneError(f"MuJoCo could not load the hand URDF: {e}") from e
        o = spec.option
        o.timestep = self.step_s / SUBSTEPS
        o.gravity = scenario["gravity_m_s2"]
        o.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        cones = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
        o.cone = cones[scenario["friction_cone"]]
        o.solver = mujoco.mjtSolver.mjSOL_NEWTON
        palm = spec.body("palm")
        if palm is None:
            raise SceneError("hand URDF: no palm link")
        pose = scenario["palm_in_world"]
        palm.pos, palm.quat = pose["position_m"], wxyz(pose["orientation_xyzw"])
        for joint in spec.joints:
            joint.damping = [0.0, 0.0, 0.0]
        missing = [n for n in scenario["joint_names"] if spec.joint(n) is None]
        if missing:
            raise SceneError(f"hand URDF: joints {missing} missing")
        servo = scenario["servo"]
        k, d, limit = servo["stiffness_nm_per_rad"], servo["damping_nms_per_rad"], servo["max_torque_nm"]
        for n in scenario["joint_names"]:
            spec.add_actuator(
                name=n, target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED, gainprm=[k] + [0] * 9,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE, biasprm=[0, -k, -d] + [0] * 7,
                forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE, forcerange=[-limit, limit],
                ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
            )
        hand_bodies = [b for b in spec.bodies if b.name and b.name != "world"]
        tips = 0
        for body in hand_bodies:
            tips += body.name.endswith("distal") and finger_of(body.name) is not None
            for geom in body.geoms:
                geom.friction = [scenario["finger_friction"], 0.0, 0.0]
                geom.condim, geom.solref, geom.solimp = 3, CONTACT_SOLREF, CONTACT_SOLIMP
        if tips != frames.FINGERS:
            raise SceneError(f"hand URDF: {tips} fingertip links, not {frames.FINGERS}")
        # A finger never touches itself or the palm: their capsules overlap at the joints.
        for i, a in enumerate(hand_bodies):
            for b in hand_bodies[i + 1:]:
                fa, fb = finger_of(a.name), finger_of(b.name)
                if fa == fb or fa is None or fb is None:
                    spec.add_exclude(bodyname1=a.name, bodyname2=b.name)
        pose = scenario["object_pose_world"]
        body = spec.worldbody.add_body(name="object", pos=pose["position_m"], quat=wxyz(pose["orientation_xyzw"]))
        body.add_freejoint(name="object")
        object_geom(body, scenario["object"], scenario["finger_friction"])
        # The weld's anchor at the object's origin, its relative pose the start's (a zero
        # quaternion: the pose in the model's reference configuration), torque scale 1.
        weld = [0.0] * 10 + [1.0]
        spec.add_equality(
            name="grasp", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1="object",
            data=weld + [0.0] * (mujoco.mjNEQDATA - len(weld)), solref=WELD_SOLREF, solimp=CONTACT_SOLIMP,
        )
        return spec

    def set_object_fixed(self, fixed):
        """Holds the object where it started (the grasp phase) or frees it."""
        self.data.eq_active[0] = int(fixed)

    @property
    def object_fixed(self):
        return bool(self.data.eq_active[0])

    def command(self, targets):
        self.targets = list(targets)

    def apply_servos(self):
        self.data.ctrl[:] = self.targets

    def physics_step(self):
        mujoco.mj_step(self.model, self.data, nstep=SUBSTEPS)

    def step(self):
        """Applies the servos for the current targets and advances one step."""
        self.apply_servos()
        self.physics_step()

    def joint_angles(self):
        return self.data.qpos[self.qpos_of_joints].tolist()

    def object_position(self):
        return self.data.qpos[self.object_qpos:self.object_qpos + 3].tolist()

    def to_palm(self, point):
        mujoco.mju_sub3(self._offset, np.asarray(point, dtype=float), self.palm_position)
        mujoco.mju_mulMatTVec3(self._vector, self.palm_rotation, self._offset)
        return self._vector.tolist()

    def sense(self, state, truth):
        """Fills a SimState's joints, fingertips and object pose and a GroundTruth's body, from
        the contacts the last step's solver pushed on."""
        m, d = self.model, self.data
        tips = Fingertips(self.total_force)
        non_tip = collisions = 0
        contacts = d.contact
        for i in range(d.ncon):
            g1, g2 = contacts.geom1[i], contacts.geom2[i]
            if contacts.efc_address[i] < 0:
                continue  # not in the solver: no touch
            mujoco.mj_contactForce(m, d, i, self._force)
            force = self._force[0]
            if force <= 0.0:
                continue
            if g1 == self.object_geom or g2 == self.object_geom:
                hand = g2 if g1 == self.object_geom else g1
                finger = self.tip_geom.get(hand)
                if finger is None:
                    if self.geom_finger[hand] is not None:
                        non_tip |= 1 << self.geom_finger[hand]
                    continue
                # The contact frame's normal points from geom1 to geom2: on the object, outwards.
                normal = contacts.frame[i][:3]
                # The contact frame's force: normal, then the two frictional components.
                friction = (self._force[1], self._force[2])
                tips.add(finger, force, contacts.pos[i], normal if g1 == self.object_geom else -normal, friction)
            else:
                collisions |= collision_bit(self.geom_finger[g1], self.geom_finger[g2])
        position = d.qpos[self.object_qpos:self.object_qpos + 3]
        orientation = d.qpos[self.object_qpos + 3:self.object_qpos + 7]
        mujoco.mju_negQuat(self._inverse, orientation)

        def to_object(vector):
            mujoco.mju_rotVecQuat(self._vector, np.asarray(vector, dtype=float), self._inverse)
            return self._vector.tolist()

        tips.write(state, truth, self.to_palm, to_object)
        state.joint_angles_rad[:] = self.joint_angles()
        mujoco.mju_mulQuat(self._quat, self.palm_quat_inverse, orientation)
        w, x, y, z = self._quat
        state.object_pose_palm.position_m[:] = self.to_palm(position)
        state.object_pose_palm.orientation_xyzw[:] = (x, y, z, w)
        # A free joint's velocity: linear in the world frame, angular in the body's.
        velocity = d.qvel[self.object_dof:self.object_dof + 6]
        mujoco.mju_rotVecQuat(self._vector, velocity[3:], orientation)
        w, x, y, z = orientation
        truth.object_pose_world.position_m[:] = position.tolist()
        truth.object_pose_world.orientation_xyzw[:] = (x, y, z, w)
        truth.object_linear_velocity_m_s[:] = velocity[:3].tolist()
        truth.object_angular_velocity_rad_s[:] = self._vector.tolist()
        truth.finger_collisions = collisions
        truth.non_tip_object_contacts = non_tip
        truth.object_fixed = int(self.object_fixed)

    def close(self):
        self.model = self.data = None
