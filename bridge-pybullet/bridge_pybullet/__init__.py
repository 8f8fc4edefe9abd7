"""inhand's Python simulator process, with two engines: `python -m bridge_pybullet [--sim
pybullet|mujoco-py]` takes the place of `inhand-sim-rapier` in a run (`inhand run --sim pybullet`,
`--sim mujoco-py`), speaking the same frames and lockstep protocol over iceoryx2."""
