"""sfm_env: a fast Social Force Model crowd simulator with body force and sliding friction,
and a PettingZoo parallel environment around it.

    >>> import sfm_env
    >>> scene = sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=4.0), seed=0)
    >>> sim = sfm_env.Simulator(scene, dt=1e-4)
    >>> t_e = sim.run_until_evacuated(fraction=0.8)
"""
from . import _numba_cache  # noqa: F401  (first: keys the kernel cache by the package source)
from . import scenarios
from .errors import InvalidParameter, PolicyError, SFMError, SimulationUnstable, UnknownOption
from .geometry import Direction, Route
from .params import SFMParams
from .scene import Reinjection, Scene
from .simulator import Simulator
from . import envs  # registers the PettingZoo ids (sfm_env/Bottleneck-v0, ...)
from .evaluation import evaluate
from .vector import make_vec
from . import tasks

__version__ = "0.1.0"

__all__ = [
    "SFMParams", "Scene", "Simulator", "Route", "Direction", "Reinjection", "scenarios",
    "SFMError", "InvalidParameter", "UnknownOption", "SimulationUnstable", "PolicyError", "__version__",
    "envs", "evaluate", "make_vec", "tasks",
]
