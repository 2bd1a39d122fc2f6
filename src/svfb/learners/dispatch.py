"""How the engine and the interactive session reach a learner's code, by the type of its params.

Each learner module defines ``perceive``, ``choose`` and ``learn`` (compiled) and a
NamedTuple of settings; :func:`register` files them under that NamedTuple's type.
Compiled callers (the engine) get the learner's functions inlined at compile time,
chosen by the params' type, so one engine specialises to each learner with no
per-step branching. Python callers (the session) get the same functions by lookup.
"""

from __future__ import annotations

from numba.extending import overload

from svfb.compiled import STEP_FUNCTION_OPTIONS

_REGISTRY: dict[type, tuple] = {}


def register(params_type: type, perceive, choose, learn) -> None:
    """File a learner's three compiled step functions under its params type."""
    _REGISTRY[params_type] = (perceive, choose, learn)


def functions_of(params_type: type) -> tuple:
    try:
        return _REGISTRY[params_type]
    except KeyError:
        raise TypeError(f"no learner is registered for {params_type.__name__}") from None


def perceive(params, state, s, guidance):
    """Before acting: take the guidance signal (-1 for none); return the recalled signal (-1 for none)."""
    return functions_of(type(params))[0](params, state, s, guidance)


def choose(params, state, s, stream):
    """Pick the action for perceived state ``s``."""
    return functions_of(type(params))[1](params, state, s, stream)


def learn(params, state, s, g, a, r, has_reward, s_next, terminal):
    """After acting: learn from the reward (feedback or goal-based) of action ``a`` in ``s``."""
    return functions_of(type(params))[2](params, state, s, g, a, r, has_reward, s_next, terminal)


# The overloads compile each learner's own Python function as the implementation, so the
# engine calls the learner directly, with no wrapper in between.
@overload(perceive, jit_options=STEP_FUNCTION_OPTIONS)
def _perceive_compiled(params, state, s, guidance):
    return functions_of(params.instance_class)[0].py_func


@overload(choose, jit_options=STEP_FUNCTION_OPTIONS)
def _choose_compiled(params, state, s, stream):
    return functions_of(params.instance_class)[1].py_func


@overload(learn, jit_options=STEP_FUNCTION_OPTIONS)
def _learn_compiled(params, state, s, g, a, r, has_reward, s_next, terminal):
    return functions_of(params.instance_class)[2].py_func
