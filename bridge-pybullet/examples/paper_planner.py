"""The paper's contact force planner (eq. 3–5) in numpy: directions from each contact to the
contacts' centroid (eq. 3), magnitudes in the null space of the directions' matrix, so that
the forces sum to zero (eq. 4), the one closest to equal forces scaled to the mean grip (eq. 5).
Where that vector has an entry not strictly positive, the distances to the centroid (their
forces sum to zero by construction) are used; where those are not either (a contact at the
centroid), there is no plan, as in inhand's planner.

Checked against inhand's own planner (`inhand_controller.plan_forces`) on a recorded episode:
    python bridge-pybullet/examples/paper_planner.py runs/cylinder-translate-y-1/episode.log"""

import sys

import numpy as np


def strictly_positive(magnitudes, used):
    largest = magnitudes.max()
    return largest > 0 and bool(np.all(magnitudes[used] > 1e-3 * largest))


def plan_forces(points, used, grip_force_n):
    """(directions (4, 3), magnitudes (4,), centroid (3,)) for contacts `points` (4, 3)."""
    points, used = np.asarray(points, dtype=float), np.asarray(used, dtype=bool)
    centroid = points[used].mean(axis=0)
    to_centre = np.where(used[:, None], centroid - points, 0.0)
    distances = np.linalg.norm(to_centre, axis=1)
    directions = np.divide(to_centre, distances[:, None], out=np.zeros_like(to_centre), where=used[:, None])
    # Eq. 4: F̂ f = 0. The row space of F̂ from its SVD; remove it from the all-ones vector.
    _, sigma, v_t = np.linalg.svd(directions.T)
    ones = used.astype(float)
    row_space = v_t[: len(sigma)][sigma > 1e-9 * max(sigma.max(), 1.0)]
    magnitudes = ones - row_space.T @ (row_space @ ones)
    if not strictly_positive(magnitudes, used):
        magnitudes = np.where(used, distances, 0.0)
    if not strictly_positive(magnitudes, used):
        raise ValueError("no force plan: no strictly positive magnitudes")
    return directions, magnitudes * grip_force_n * used.sum() / magnitudes.sum(), centroid


if __name__ == "__main__":
    import inhand_controller
    from bridge_pybullet.log import read_log

    log = read_log(sys.argv[1])
    tips = log.sensed["fingertips"]
    worst, planned, unplannable = 0.0, 0, 0
    for points, touching in zip(tips["location_palm_m"], tips["in_contact"] != 0):
        if touching.sum() < 2:
            continue
        answers = []
        for planner in (plan_forces, inhand_controller.plan_forces):
            try:
                answers.append(planner(points.tolist(), touching.tolist(), 1.0))
            except ValueError:
                answers.append(None)
        mine, theirs = answers
        assert (mine is None) == (theirs is None), "one planner found a plan, the other none"
        if mine is None:
            unplannable += 1
            continue
        planned += 1
        worst = max(worst, *(np.abs(np.asarray(a) - np.asarray(b)).max() for a, b in zip(mine, theirs)))
    print(f"{planned} plans, numpy and inhand's differ by at most {worst:.2e}; {unplannable} states neither plans")
