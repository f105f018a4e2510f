"""The input vector u, defined once (the counterpart of state.py for x).

Layout for a vehicle with k control surfaces (length k + 1 + 6):

    surfaces          k   deflections in vehicle-file order, rad          actuated
    throttle          1   0..1                                            actuated
    wind_body_mps     3   u_w, v_w, w_w: air-mass velocity at the CG,     unactuated
                          body axes, m/s (air-relative velocity = v_body - wind_body)
    gust_rate_radps   3   p_g, q_g, r_g: air-mass angular rate, body      unactuated
                          axes, rad/s (the rate terms see p - p_g, ...)

Actuated channels go through the actuator model (clamp, rate limit) in
`rk4.actuate`; unactuated channels are set from outside (a wind model, a
gust) and enter the equations as they are.  The actuated block is in the
order of `Vehicle.controls` (surfaces in file order, then the throttle), so
command vectors, limits and linear-model inputs share one index.

The layout depends on k, so positions are functions of the vector length,
callable from kernels and from Python alike.  Nothing outside this module
writes bare offsets into u.
"""

from __future__ import annotations

from flexflight.server.core.jit import kernel

N_THROTTLE = 1
N_WIND = 3
N_GUST_RATE = 3
N_UNACTUATED = N_WIND + N_GUST_RATE

# Unactuated groups, in vector order after the throttle: (name, components, unit).
UNACTUATED_GROUPS = (
    ("wind_body_mps", ("u", "v", "w"), "m/s"),
    ("gust_rate_radps", ("p", "q", "r"), "rad/s"),
)

SURFACE_UNIT = "rad"
THROTTLE_UNIT = "1"


@kernel
def n_surfaces(n_inputs):
    return n_inputs - N_THROTTLE - N_UNACTUATED


@kernel
def throttle_index(n_inputs):
    return n_inputs - N_UNACTUATED - 1


@kernel
def wind_index(n_inputs):
    """Index of wind_body_mps.u; v and w follow."""
    return n_inputs - N_UNACTUATED


@kernel
def gust_rate_index(n_inputs):
    """Index of gust_rate_radps.p; q and r follow."""
    return n_inputs - N_GUST_RATE


def n_inputs(n_actuated: int) -> int:
    return n_actuated + N_UNACTUATED


def n_actuated(n_inputs_: int) -> int:
    return n_inputs_ - N_UNACTUATED


def actuated_slice(n_actuated_: int) -> slice:
    return slice(0, n_actuated_)


def wind_slice(n_actuated_: int) -> slice:
    return slice(n_actuated_, n_actuated_ + N_WIND)


def gust_rate_slice(n_actuated_: int) -> slice:
    return slice(n_actuated_ + N_WIND, n_actuated_ + N_UNACTUATED)


def channel_unit(kind: str) -> str:
    """Unit of an actuated channel of the given Control.kind ('surface' or 'throttle')."""
    return THROTTLE_UNIT if kind == "throttle" else SURFACE_UNIT


def input_groups(controls) -> list[tuple[str, slice, tuple[str, ...], str]]:
    """Every input: (name, slice, component names, unit), in vector order.

    `controls` is `Vehicle.controls`; each actuated channel is its own group
    named by its wire name ('elevator_rad', 'throttle').
    """
    groups = [(c.wire_name, slice(i, i + 1), (), channel_unit(c.kind)) for i, c in enumerate(controls)]
    offset = len(controls)
    for name, comps, unit in UNACTUATED_GROUPS:
        groups.append((name, slice(offset, offset + len(comps)), comps, unit))
        offset += len(comps)
    return groups


def input_table(controls, actuated_only: bool = False) -> list[tuple[str, str]]:
    """(flat name, unit) of every input in vector order: 'elevator_rad', 'throttle', 'wind_body_mps.w', ..."""
    table = []
    for name, _, comps, unit in input_groups(controls):
        if not comps:
            table.append((name, unit))
        elif not actuated_only:
            table += [(f"{name}.{c}", unit) for c in comps]
    return table


def input_names(controls, actuated_only: bool = False) -> list[str]:
    return [name for name, _ in input_table(controls, actuated_only)]


def input_units(controls, actuated_only: bool = False) -> list[str]:
    return [unit for _, unit in input_table(controls, actuated_only)]
