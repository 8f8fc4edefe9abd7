"""inhand's PyBullet simulator process: `python -m bridge_pybullet` takes the place of
`inhand-sim-rapier` in a run (`inhand run --sim pybullet`), speaking the same frames and
lockstep protocol over iceoryx2."""
