"""inhand from Python: your controller in a run (`inhand run --controller
python:MODULE:CLASS`, see `inhand.controller`), the object-blind `Episode` and `Sensed`
state it is given, and the Gymnasium environment `inhand/InHand-v0` (`inhand.env`)."""

from .episode import Episode
from .sensed import Sensed

__all__ = ["Episode", "Sensed"]

try:
    import gymnasium

    # The entry point limits an episode to its steps: `env.spec.max_episode_steps` is its length.
    gymnasium.register(id="inhand/InHand-v0", entry_point="inhand.env:make_env")
except ImportError:  # the environment needs gymnasium; a controller does not
    pass
