"""The bridge's two physics engines, one scene class each, with the same interface (see
`scene.py` for PyBullet's and `mujoco_scene.py` for MuJoCo's). Each engine's library loads only
when a run asks for it."""

ENGINES = ("pybullet", "mujoco-py")
# Each engine's simulator process, as `inhand contract` names it (`--sim mujoco` is the Rust host,
# inhand-sim-mujoco; this package is MuJoCo's Python host).
SIMULATORS = {"pybullet": "bridge-pybullet", "mujoco-py": "bridge-mujoco"}


class MissingEngine(Exception):
    pass


def scene_class(engine):
    """The Scene class of `engine`; a missing library names the command that installs it."""
    try:
        if engine == "pybullet":
            from .scene import Scene
        elif engine == "mujoco-py":
            from .mujoco_scene import Scene
        else:
            raise MissingEngine(f"--sim {engine}: the bridge's engines are {', '.join(ENGINES)}")
    except ImportError as e:
        raise MissingEngine(
            f"--sim {engine}: {e.name} is not installed in the bridge's environment: "
            "set it up with: bash scripts/setup-bridge.sh"
        ) from e
    return Scene


# Each engine's library as its package is installed (the run's provenance names it).
LIBRARIES = {"pybullet": ("PyBullet", "pybullet"), "mujoco-py": ("MuJoCo", "mujoco")}


def library_of(engine):
    """(name, version) of `engine`'s physics library, as installed."""
    from importlib.metadata import version

    name, package = LIBRARIES[engine]
    return name, version(package)
