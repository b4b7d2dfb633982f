"""The coupling state of one instance: what the algorithm keeps about it between communication points.

The master's parts after libcosim's split: the *system* (``cosim.system``, ``cosim.instance``) wraps each FMU (push the
inputs, step, pull the outputs, get and set its state) and keeps nothing of the coupling; the
*algorithm* (``cosim.algorithms``) owns one :class:`Coupling` per instance (the connections that feed
it, the history of the values it published, the step it is in); the *modifiers* (``cosim.events``)
change inputs after the algorithm wrote them; the *observers* (``cosim.observers``) read what the
algorithm published and nothing else.
"""
from __future__ import annotations

import math
from typing import NamedTuple


class Link(NamedTuple):
    """A connection as the algorithm uses it: ``inputs[slot] = factor * source.published[index] + offset``."""

    slot: int            # the target's input slot (``Instance.in_list``)
    source: "Coupling"   # the source instance's coupling state
    index: int           # the source variable's index in its published values (``Instance.index_of``)
    factor: float
    offset: float
    held: bool = False   # sent as published, never extrapolated (an inertia's <port>.J: must stay positive)
    low: float = -math.inf    # the target input's declared range, which an extrapolated value keeps to
    high: float = math.inf    # (:func:`within_range`)


class Coupling:
    """One instance's coupling state, owned and written by the algorithm only.

    ``published`` is what the instance's consumers and the observers see at the last communication
    point, ``previous`` what they saw one base step before (equal, the same list, while a multi-rate
    instance is inside its own step: ``held``), ``history`` the (time, values) points the
    extrapolation reads, ``macro_step`` the length of the instance's step just taken and
    ``just_stepped`` whether it stepped in the last base step.
    """

    __slots__ = ("instance", "name", "step_multiple", "links", "hist_t", "hist_v", "pub", "pub_prev",
                 "pending", "macro_step", "just_stepped", "pre_hist", "modifiers", "multiple", "next_k")

    def __init__(self, instance, modifiers=None):
        self.instance = instance
        self.name = instance.name
        self.step_multiple = instance.step_multiple
        self.links: list = []           # [Link] feeding this instance's inputs
        self.hist_t: list = []          # times of the published points, oldest first
        self.hist_v: list = []          # the published values at those times
        self.pub = None                 # values published at the last communication point
        self.pub_prev = None            # ... at the one before (``held``: the same object)
        self.pending = None             # end time of a multi-rate step not yet published
        self.macro_step = 0.0           # length of the instance's step just taken
        self.just_stepped = True
        self.pre_hist = None            # history before the step (the step-size control's estimate)
        self.modifiers = modifiers      # cosim.events.InputModifiers of the instance, or None
        self.multiple = self.step_multiple  # the step multiple of its current step (``refine``: smaller)
        self.next_k = 0                 # the base step at which it steps next (multi-rate)

    @property
    def published(self) -> list:
        return self.pub

    @property
    def previous(self) -> list:
        return self.pub_prev

    @property
    def held(self) -> bool:
        """True while the instance is inside a multi-rate step: no new value this base step."""
        return self.pub_prev is self.pub

    def value(self, name: str) -> float:
        """The published value of the instance's observed variable ``name``."""
        return self.pub[self.instance.index_of(name)]


def within_range(value: float, low: float, high: float, latest: float) -> float:
    """An extrapolated input ``value`` kept to its target's declared range ``[low, high]`` while the
    source's latest value ``latest`` (after the connection's factor and offset) lies in it: the source's
    trajectory stays in the range, so its mean over the step does too, and the range's nearer end is
    closer to that mean than a value outside. A pedal released to 0 extrapolated to -0.02 is sent as 0;
    a latest value already outside the range is sent extrapolated, for the target to refuse as at order 0."""
    if value < low <= latest:
        return low
    if value > high >= latest:
        return high
    return value
