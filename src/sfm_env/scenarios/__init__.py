"""Built-in scenes of the paper: :func:`bottleneck` and :func:`corridor`."""
from .bottleneck import bottleneck
from .corridor import corridor

__all__ = ["bottleneck", "corridor"]
