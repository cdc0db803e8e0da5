"""Where the mission's time goes: the cost of a simulated millisecond by system, from a
profile hook that charges the time to the system whose method runs."""

from __future__ import annotations

import sys
import time

from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.run import simulate_mission
from aerial_manip.loops.mission.scenario import MissionScenario


def _callback_owners(diagram) -> dict:
    """The code object of every method of every Python system's class in ``diagram`` ->
    the names of the systems that run it, joined by " | " (a base class's methods are
    shared by every system of its subclasses)."""
    owners: dict = {}
    for system in diagram.GetSystems():
        for cls in type(system).__mro__:
            if cls.__module__.startswith("pydrake") or cls is object:
                break
            for member in vars(cls).values():
                code = getattr(getattr(member, "__func__", member), "__code__", None)
                if code is not None and system.get_name() not in owners.setdefault(code, []):
                    owners[code].append(system.get_name())
    return {code: " | ".join(names) for code, names in owners.items()}


class _SystemClock:
    """A ``sys.setprofile`` hook that charges the time between events to the innermost
    system whose method is running, or to Drake (inside ``Eval`` and ``AdvanceTo``, which
    may call back into other systems)."""

    _DRAKE = "drake_and_dispatch"
    # The calls through which Drake runs other systems' code (the rest of Drake's API that
    # a method calls, e.g. SetFromVector, counts as that method's).
    _REENTRANT = frozenset(("Eval", "EvalVectorInput", "EvalAbstractInput", "AdvanceTo", "Initialize"))

    def __init__(self, owners: dict):
        self._owners, self.seconds = owners, {}
        self._stack, self._last = [self._DRAKE], time.perf_counter()
        # Drake's calls into a system's Python method (callbacks: events and output
        # calculations), and the Python code's calls back into Drake (Eval and the like).
        self.callbacks = self.reentries = 0

    def __call__(self, frame, event, argument):
        now = time.perf_counter()
        top = self._stack[-1]
        self.seconds[top] = self.seconds.get(top, 0.0) + now - self._last
        if event == "call":
            owner = self._owners.get(frame.f_code)
            self.callbacks += owner is not None and top == self._DRAKE
            self._stack.append(owner if owner is not None else top)
        elif event == "return":
            if len(self._stack) > 1:
                self._stack.pop()
        elif event == "c_call":
            reentrant = getattr(argument, "__name__", "") in self._REENTRANT
            self.reentries += reentrant and top != self._DRAKE
            self._stack.append(self._DRAKE if reentrant else top)
        elif event in ("c_return", "c_exception") and len(self._stack) > 1:
            self._stack.pop()
        self._last = time.perf_counter()


def mission_step_costs(horizon_s: float) -> dict:
    """Where a simulated millisecond of the default mission goes, over its first
    ``horizon_s``: µs per simulated ms by system (``us_per_ms``: the time while a method
    of that system runs, not counting its calls into Drake for other systems' values)
    and ``drake_and_dispatch``: the rest (the plant, Drake's C++ systems and events, the
    calls into Python). Each system's share is measured with a profile hook and applied
    to the cost of the same run without it (``plain_us_per_ms``; ``profiled_us_per_ms``:
    with it). The hook slows Python more than C++, so the Python systems' shares are
    upper estimates and Drake's a lower one. Both runs fly one diagram (each from a fresh
    context: the same mission). ``python_callbacks_per_step``: how often Drake calls a
    Python system's method in a plant step; ``python_reentries_per_step``: how often those
    methods call back into Drake (``Eval`` of an input, ...): each crossing costs a few µs
    whatever the arithmetic (FACTS.md)."""
    md = make_mission_diagram(MissionScenario(duration_s=horizon_s))
    start = time.perf_counter()
    simulate_mission(md)
    plain = time.perf_counter() - start
    clock = _SystemClock(_callback_owners(md.diagram))
    start = time.perf_counter()
    sys.setprofile(clock)
    try:
        simulate_mission(md)
    finally:
        sys.setprofile(None)
    total = time.perf_counter() - start
    scale = 1e3 / horizon_s  # s over horizon_s -> µs per simulated ms
    hooked = sum(clock.seconds.values())
    # Each system's share of the hooked run, applied to the plain run's cost.
    costs = {
        name: seconds / hooked * plain * scale for name, seconds in sorted(clock.seconds.items(), key=lambda x: -x[1])
    }
    steps = horizon_s / md.flown.plant_time_step_s
    return dict(
        horizon_s=horizon_s,
        us_per_ms=costs,
        profiled_us_per_ms=total * scale,
        plain_us_per_ms=plain * scale,
        # What the dispatch costs with: Drake entering Python, Python re-entering Drake.
        python_callbacks_per_step=clock.callbacks / steps,
        python_reentries_per_step=clock.reentries / steps,
    )
