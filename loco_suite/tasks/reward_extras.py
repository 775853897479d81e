"""User-defined reward terms: `RewardConfig.extra_terms` entries, name -> (function, weight).

A function is `(inputs: RewardInputs, config: RewardConfig) -> value` or a "module:function"
string (for JSON kwargs); entries are validated when the config is made.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

TermFunction = Callable[..., float | NDArray[np.float64]]
"""A reward term: the raw (unweighted) value from a step's RewardInputs and RewardConfig."""
ExtraTerms = tuple[tuple[str, tuple[TermFunction | str, float]], ...]
"""RewardConfig.extra_terms once normalised: (name, (function or "module:function", weight))."""


def import_term(path: str) -> TermFunction:
    """The callable at "module:function" (raises ValueError saying why there is none);
    looked up at every use (a sys.modules lookup once imported), so it follows reloads."""
    module_name, _, attr = path.partition(":")
    if not (module_name and attr):
        raise ValueError(f"{path!r} is not of the form 'module:function'")
    try:
        target = importlib.import_module(module_name)
        for part in attr.split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot import {path!r} ({exc})") from None
    if not callable(target):
        raise ValueError(f"{path!r} is not callable")
    return target


def normalise_extra_terms(spec: Any, builtin_weights: Mapping[str, str]) -> ExtraTerms:
    """Validated (name, (function, weight)) pairs, in order, from a mapping or pairs;
    `builtin_weights` (built-in term -> its weight field) names the terms that may not clash."""
    builtin = ", ".join(f"{n} ({field})" for n, field in builtin_weights.items())

    def error(name: Any, problem: str) -> ValueError:
        return ValueError(f"RewardConfig.extra_terms[{name!r}]: {problem}; entries are name -> "
                          f"(function or 'module:function', weight); built-in terms: {builtin}")

    try:
        entries = dict(spec).items()
    except (TypeError, ValueError):
        raise error("?", f"expected a mapping, got {spec!r}") from None
    normalised = []
    for name, entry in entries:
        try:
            function, weight = entry
            weight = float(weight)
        except (TypeError, ValueError):
            raise error(name, f"expected (function, weight), got {entry!r}") from None
        if not isinstance(name, str) or not name:
            raise error(name, "the name must be a non-empty string")
        if name in builtin_weights:
            raise error(name, "the name clashes with a built-in term (set its weight)")
        if isinstance(function, str):
            try:
                import_term(function)
            except ValueError as exc:
                raise error(name, str(exc)) from None
        elif not callable(function):
            raise error(name, f"{function!r} is neither callable nor 'module:function'")
        if not np.isfinite(weight):
            raise error(name, f"the weight must be finite, got {weight}")
        normalised.append((name, (function, weight)))
    return tuple(normalised)
