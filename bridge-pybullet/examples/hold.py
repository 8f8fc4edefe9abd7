"""A hold controller: each finger closes until its fingertip touches, then every joint holds.
`inhand run --controller python:bridge-pybullet/examples/hold.py:Hold`."""

import numpy as np

# How each joint closes (thumb THJ5…THJ1, then J4…J1 of the first, middle and ring fingers).
CLOSE = np.array([1, 0, 0, 0, 1] + [0, 1, 0.5, 0] * 3) * 0.001  # rad per cycle


class Hold:
    def reset(self, episode):
        self.low, self.high = episode.joint_limits_rad.T
        self.targets = None

    def step(self, sensed):
        if self.targets is None:
            self.targets = np.array(sensed.joint_angles_rad)  # a copy: views live for this call
        if sensed.phase == "grasp":
            self.targets += np.repeat(~sensed.tip_in_contact, [5, 4, 4, 4]) * CLOSE
        return np.clip(self.targets, self.low, self.high)
