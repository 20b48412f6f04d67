"""Scene constructors reject unknown options with an SFMError naming the valid ones."""
from __future__ import annotations

import functools
import inspect

from ..errors import UnknownOption


def reject_unknown_options(func):
    """Turn an unexpected keyword argument into :class:`~sfm_env.errors.UnknownOption` (keeps the real signature)."""
    signature = inspect.signature(func)
    valid = [name for name, p in signature.parameters.items() if p.kind is not p.VAR_KEYWORD]

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise UnknownOption(f"{func.__name__}() got unknown option(s) {unknown}; valid options: {valid}")
        return func(*args, **kwargs)

    return wrapper
