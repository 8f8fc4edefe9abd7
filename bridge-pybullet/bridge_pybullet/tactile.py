"""Tactile sensing as rapier's scene does it, for every engine of the bridge: each fingertip
sums the normal force of its touching contacts with the object and reports their
force-weighted location (in the palm frame) and, as ground truth, their force-weighted normal
on the object (pointing at the hand). Its force reading is that normal force, or, with the
scenario's `force_reading = "total"`, the sum of each contact's whole force magnitude (normal
and friction)."""

import math

from . import frames


class Fingertips:
    """The touching contacts of one step, summed per fingertip."""

    def __init__(self, total_force=False):
        # Per finger: [force, force-weighted point (world), force-weighted normal (world),
        # the force reading].
        self.tips = [[0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0] for _ in range(frames.FINGERS)]
        self.total_force = total_force

    def add(self, finger, force, point, normal, friction=(0.0, 0.0)):
        """One touching contact (normal force `force` > 0) of `finger`'s distal link, at
        `point`, with the object's outward `normal` (both in the world frame) and its two
        frictional force components, which a total-force reading adds in."""
        tip = self.tips[finger]
        tip[0] += force
        tip[3] += math.sqrt(force * force + friction[0] ** 2 + friction[1] ** 2) if self.total_force else force
        for axis in range(3):
            tip[1][axis] += point[axis] * force
            tip[2][axis] += normal[axis] * force

    def write(self, state, truth, to_palm, to_object):
        """Fills the fingertips of `state` and the contacts of `truth`; `to_palm(point)` is a
        world point in the palm frame, `to_object(vector)` a world vector in the object frame."""
        for f, (force, weighted_point, weighted_normal, reading) in enumerate(self.tips):
            sensed, true = state.fingertips[f], truth.contacts[f]
            if force <= 0.0:
                sensed.location_palm_m[:] = (0.0, 0.0, 0.0)
                sensed.force_n, sensed.in_contact = 0.0, 0
                true.point_world_m[:] = true.normal_world[:] = true.normal_object[:] = (0.0, 0.0, 0.0)
                true.force_n, true.in_contact = 0.0, 0
                continue
            point = [x / force for x in weighted_point]
            length = math.sqrt(sum(n * n for n in weighted_normal)) or 1.0
            normal = [n / length for n in weighted_normal]
            sensed.location_palm_m[:] = to_palm(point)
            sensed.force_n, sensed.in_contact = reading, 1
            true.point_world_m[:] = point
            true.normal_world[:] = normal
            true.normal_object[:] = to_object(normal)
            true.force_n, true.in_contact = force, 1


def collision_bit(finger_a, finger_b):
    """The ground truth's bit for a contact between two fingers (0 for one finger with itself)."""
    if finger_a is None or finger_b is None or finger_a == finger_b:
        return 0
    i, j = min(finger_a, finger_b), max(finger_a, finger_b)
    return 1 << (i * frames.FINGERS + j)
