"""Physical behaviour of the bridge's scenes, PyBullet's and MuJoCo's, against what rapier's
does: servos as rapier's overdamped spring-damper, the object fixed in the grasp and free after
it, touching contacts only, on the object's surface, and no contact between links the filter
keeps apart. Every test runs on both engines."""

import math

import numpy as np
import pytest

from bridge_pybullet import frames
from bridge_pybullet.engines import ENGINES, scene_class

FF_ABDUCTION = 5  # FFJ4
FLEXION = (6, 7, 8, 10, 11, 12, 14, 15, 16)  # J3, J2, J1 of the first, middle and ring fingers


@pytest.fixture(params=ENGINES)
def scene_of(scenario_of, request):
    made = []

    def make(obj="cylinder", gravity="axis"):
        made.append(scene_class(request.param)(scenario_of(obj, gravity=gravity)))
        return made[-1]

    yield make
    for scene in made:
        scene.close()


def steps(scene, targets, n):
    scene.command(targets)
    for _ in range(n):
        scene.step()


def sensed(scene):
    state, truth = frames.SimState(), frames.GroundTruth()
    scene.sense(state, truth)
    return state, truth


def closed(scene, by):
    targets = list(scene.scenario["initial_joint_angles_rad"])
    for k in FLEXION:
        targets[k] += by
    targets[3] += by  # THJ2 bends the thumb towards the fingers
    return targets


def test_a_free_joint_follows_its_target_as_rapiers_overdamped_servo(scene_of):
    # Without gravity: on the links it leaves rapier's spring servo, and MuJoCo's (the same
    # law), a steady offset of a few milliradians, which Bullet's velocity servo does not have.
    scene = scene_of(gravity="0,0,0")
    q0 = scene.joint_angles()[FF_ABDUCTION]
    targets = list(scene.scenario["initial_joint_angles_rad"])
    targets[FF_ABDUCTION] = q0 + 0.1
    servo = scene.scenario["servo"]
    tau_ms = round(1000 * servo["damping_nms_per_rad"] / servo["stiffness_nm_per_rad"])  # 20 ms
    steps(scene, targets, tau_ms)
    left = (targets[FF_ABDUCTION] - scene.joint_angles()[FF_ABDUCTION]) / 0.1
    assert 0.2 < left < 0.6, f"after one time constant {left:.2f} of the step is left (e^-1 = 0.37)"
    steps(scene, targets, 6 * tau_ms)
    assert abs(targets[FF_ABDUCTION] - scene.joint_angles()[FF_ABDUCTION]) < 0.003


def test_the_initial_posture_holds_and_nothing_touches(scene_of):
    scene = scene_of()
    steps(scene, scene.scenario["initial_joint_angles_rad"], 200)
    state, truth = sensed(scene)
    errors = [abs(a - b) for a, b in zip(state.joint_angles_rad, scene.scenario["initial_joint_angles_rad"])]
    assert max(errors) < 0.01
    assert not any(t.in_contact for t in state.fingertips)
    # Links of one finger overlap at their joints by construction: the filter keeps them apart.
    assert truth.finger_collisions == 0 and truth.non_tip_object_contacts == 0


@pytest.mark.parametrize("obj", ["cylinder", "sphere", "box"])
def test_fingertips_pressing_on_the_fixed_object_report_touches_on_its_surface(scene_of, obj):
    scene = scene_of(obj)
    start = scene.object_position()
    steps(scene, closed(scene, 0.25), 300)
    state, truth = sensed(scene)
    now = scene.object_position()
    # Bullet's fixed constraint holds it to 0.1 mm; MuJoCo's weld, a soft constraint, gives
    # about that much under this press (every finger at full torque, some 50 N).
    assert math.dist(start, now) < 2e-4, "the object is fixed through the grasp"
    assert truth.object_fixed == 1
    touching = [f for f in range(frames.FINGERS) if state.fingertips[f].in_contact]
    assert len(touching) >= 3, [t.force_n for t in state.fingertips]
    shape = scene.scenario["object"]["shape"]
    for f in touching:
        contact = truth.contacts[f]
        assert state.fingertips[f].force_n > 0 and contact.force_n == state.fingertips[f].force_n
        p = contact.point_world_m
        offset = [p[a] - now[a] for a in range(3)]
        # On the surface (the point is midway between the bodies' points, under 1 mm apart),
        # the normal pointing from the object out towards the fingertip.
        if shape["shape"] == "cylinder":
            assert abs(math.hypot(offset[0], offset[1]) - shape["radius_m"]) < 1e-3
            outward = [offset[0], offset[1], 0.0]
        elif shape["shape"] == "sphere":
            assert abs(math.dist(p, now) - shape["radius_m"]) < 1e-3
            outward = offset
        else:
            face = min(range(3), key=lambda a: abs(abs(offset[a]) - shape["size_m"][a] / 2))
            assert abs(abs(offset[face]) - shape["size_m"][face] / 2) < 1e-3
            outward = [math.copysign(1.0, offset[a]) if a == face else 0.0 for a in range(3)]
        norm = math.sqrt(sum(x * x for x in outward))
        alignment = sum(n * x / norm for n, x in zip(contact.normal_world, outward))
        assert alignment > 0.9, (f, list(contact.normal_world), outward)
        # The palm-frame location is the same point.
        palm = scene.scenario["palm_in_world"]
        x, y, z, w = palm["orientation_xyzw"]
        rotation = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        back = rotation @ np.array(state.fingertips[f].location_palm_m) + np.array(palm["position_m"])
        assert math.dist(back, p) < 1e-6


def test_pressing_harder_gives_more_force(scene_of):
    light, firm = scene_of(), scene_of()
    steps(light, closed(light, 0.12), 300)
    steps(firm, closed(firm, 0.3), 300)
    total = lambda s: sum(t.force_n for t in sensed(s)[0].fingertips)  # noqa: E731
    assert total(firm) > 1.3 * total(light) > 0


@pytest.mark.parametrize("gravity, axis", [("axis", 2), ("sideways", 0), ("0,0,-3", 2)])
def test_released_the_object_falls_freely_along_the_scenarios_gravity(scene_of, gravity, axis):
    scene = scene_of(gravity=gravity)
    scene.set_object_fixed(False)
    opened = list(scene.scenario["initial_joint_angles_rad"])
    start = sensed(scene)[1].object_pose_world.position_m[axis]
    # 50 ms: 12 mm at g, before the object reaches the palm or a finger.
    t = 0.05
    steps(scene, opened, round(t / scene.step_s))
    state, truth = sensed(scene)
    g = scene.scenario["gravity_m_s2"][axis]
    fallen = truth.object_pose_world.position_m[axis] - start
    assert truth.object_fixed == 0
    assert abs(fallen - 0.5 * g * t**2) < 0.1 * abs(0.5 * g * t**2), fallen
    assert abs(truth.object_linear_velocity_m_s[axis] - g * t) < 0.05


@pytest.mark.parametrize("engine", ENGINES)
def test_a_total_force_reading_exceeds_the_normal_one_on_a_sliding_contact(scenario_of, engine):
    # A heavy cylinder of friction 0.5 in a grip too light for it: released, it slides down
    # the fingertips, whose friction then reads in a total force. (Bullet's sliding contacts
    # carry about half μ·N of friction here, so the margin is 2 %, 1.03 at most for them.)
    scenario = dict(scenario_of("cylinder"), force_reading="total")
    scenario["object"] = dict(scenario["object"], mass_kg=0.5, friction=0.5)
    scene = scene_class(engine)(scenario)
    try:
        steps(scene, closed(scene, 0.25), 300)
        start = scene.object_position()[2]
        scene.set_object_fixed(False)
        sliding = 0
        for _ in range(30):
            scene.step()
            state, truth = sensed(scene)
            for f in range(frames.FINGERS):
                reading, normal = state.fingertips[f].force_n, truth.contacts[f].force_n
                if normal <= 0.0:
                    continue
                assert reading >= normal - 1e-9, (f, reading, normal)
                sliding += reading > 1.02 * normal
        assert scene.object_position()[2] < start - 0.001, "the object slides down the fingers"
        assert sliding > 10, f"sliding contacts read their friction too ({sliding} readings above 1.02 × normal)"
    finally:
        scene.close()


def test_mujocos_pyramidal_cones_are_the_scenarios_and_change_a_slide(scenario_of):
    import mujoco

    # The same heavy cylinder sliding down a light grip as above, under each cone.
    fallen = {}
    for cone in ("elliptic", "pyramidal"):
        scenario = dict(scenario_of("cylinder"), friction_cone=cone)
        scenario["object"] = dict(scenario["object"], mass_kg=0.5, friction=0.5)
        scene = scene_class("mujoco-py")(scenario)
        try:
            expected = mujoco.mjtCone.mjCONE_PYRAMIDAL if cone == "pyramidal" else mujoco.mjtCone.mjCONE_ELLIPTIC
            assert scene.model.opt.cone == expected
            steps(scene, closed(scene, 0.25), 300)
            start = scene.object_position()[2]
            scene.set_object_fixed(False)
            for _ in range(30):
                scene.step()
            fallen[cone] = start - scene.object_position()[2]
        finally:
            scene.close()
    assert min(fallen.values()) > 0.001, fallen
    # Measured: 3.7 mm elliptic, 3.3 mm pyramidal.
    assert abs(fallen["elliptic"] - fallen["pyramidal"]) > 1e-4, fallen
