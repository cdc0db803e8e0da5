"""The mission supervisor: the phase machine of the paper's sec. V experiment.

GPS navigation to the target area → vision tracking on → approach → hover close →
grasp → pull the jammed pole out → retreat → done, with guards and timeouts per phase
and an abort path (tracking lost, excessive force, timeout) that opens the gripper,
folds the arm back and hovers in place.

It reads measurements and estimates only: the navigation filter's fuselage state, the
target tracker's grasp point relative to the helicopter, the measured tcp (from the LWR's
joint sensors) and the F/T sensor. The arm's target is given relative to the arm base m
(``target_frame: base``): while reaching and pulling, only vision, the joint sensors and the
attitude enter the arm's loop, not the GPS position.

**Faults: detection** (measured signals only). The navigation filter's ``health`` output
flags a sensor *stale* when no new sample came for a few of its periods beyond its latency
(a sample bit-identical to the previous one counts as none: a noisy sensor never repeats, a
frozen one does; a fix older than the filter's history is dropped), and GPS *rejected*
after fixes in a row fail the χ² gate; meanwhile the filter propagates on what it has. The
supervisor adds vision (the target, or in the pull the fixing, not tracked) and stuck F/T
or tcp measurements (a component unchanged within ``STUCK_TOLERANCE`` for several periods:
frozen, dropped out or clipped at a rail).

**Faults: responses** (``MissionConfig.fault_hold_s``, ``abort_climb_m``): *hold* (the
helicopter's target and the phase's progress frozen; a closing gripper reopens), *retry*
(cleared within ``fault_hold_s``: the phase resumes, its settling restarted), *abort* (held
longer; at once for a navigation or F/T fault while the gripper holds the pole, an
interaction force beyond ``max_interaction_force_N``, or a timeout): the gripper opens, the
arm folds to its ready pose, the helicopter climbs from where it was. The run's summary
records the faults, the responses (time, phase, fault, response), the abort reason and
whether the run was *safe*, from the ground truth: no divergence, the helicopter within
``safe_distance_m`` of its position target wherever it holds station (its target moving
slowly for the last seconds: the PD loop's lag behind a cruising target is no loss of
station), no commanded joint torque beyond the LWR's effort limits, and after an abort the
gripper open with no load through the grasp. An IMU or joint-sensor fault longer than a few
tenths of a second is not held safely by holding alone (the attitude and arm loops run on
the predicted estimate).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from aerial_manip.control.impedance import EE_TARGET_SIZE, ee_target_vector
from aerial_manip.core.frames import FUSELAGE_STATE_SIZE, body_rates, cross3, rotation_WH, rpy_from_rotation
from aerial_manip.loops.mission.scenario import PHASES, MissionConfig

_UP_W = np.array([0.0, 0.0, 1.0])
# A measurement component that changes by no more than this between supervisor updates is
# unchanged (N for the F/T force, m for the tcp).
STUCK_TOLERANCE = 1e-9


def hover_point_W(grasp_point_W, p_H_tcp, standoff_m: float) -> np.ndarray:
    """The helicopter's position (W, m) that puts the ready tcp (``p_H_tcp``, in H) ``standoff_m``
    above ``grasp_point_W`` in a level hover at yaw 0: the close hover's goal."""
    return np.asarray(grasp_point_W, float) - np.asarray(p_H_tcp, float) + np.array([0.0, 0.0, standoff_m])


@dataclass
class SupervisorState:
    """Everything the supervisor remembers between updates (its abstract state)."""

    phase: str = "navigate"
    # Start time of the current phase, s.
    t_phase: float = 0.0
    # [name, t_start, t_end (None while running)] of every phase so far.
    log: list = field(default_factory=lambda: [["navigate", 0.0, None]])
    # The helicopter's position target (W, m).
    heli_target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # Gripper closing command (0 open … 1 closed) and the vision switch (0/1).
    grasp: float = 0.0
    vision: float = 0.0
    # The grasp point as vision places it in W (mean of the frames while closing in), m:
    # the helicopter's goal; the arm reaches relative to the tracked point instead.
    grasp_samples: list = field(default_factory=list)
    grasp_W: np.ndarray | None = None
    # Since when the current phase's settling (or release) condition holds, s.
    settled_since: float | None = None
    # Reaching: the tcp target = the tracked grasp point + this offset (W, m), which
    # shrinks at the reach speed; None before the reach.
    reach_offset_W: np.ndarray | None = None
    # The arm's target in m when it is not tied to the grasp point (pull, retreat), m.
    ee_target_m: np.ndarray | None = None
    # F/T force of the free hover (the interaction baseline), N, in m.
    ft_baseline: np.ndarray | None = None
    # Largest interaction force (|F/T force − baseline|) while grasping and pulling, N.
    max_force: float = 0.0
    # The pull, relative to the fixing (fixed in W, tracked by vision): the tcp's offset
    # from it when the gripper closed (W axes, m) and the distance the target has
    # travelled up from there, m.
    pull_offset_W: np.ndarray | None = None
    pull_travel_m: float = 0.0
    # Measured rise of the tcp relative to the fixing since the gripper closed, m (the
    # extraction guard: vision and joints).
    pull_displacement_m: float = 0.0
    retreat_goal: np.ndarray | None = None
    # Where the helicopter holds after an abort (W, m).
    abort_hold: np.ndarray | None = None
    # Gripper closings that lost the grasp point before they completed.
    grasp_retries: int = 0
    reason: str | None = None
    grasped: bool = False
    extracted: bool = False
    # Fault handling: the fault being held for and since when (None: no hold); every
    # response so far as {t, phase, fault, response} (hold, retry, abort); the last F/T
    # force and tcp readings and for how many periods each has not changed.
    hold_fault: str | None = None
    hold_since: float | None = None
    responses: list = field(default_factory=list)
    last_ft: np.ndarray | None = None
    last_tcp: np.ndarray | None = None
    ft_unchanged: int = 0
    tcp_unchanged: int = 0

    def __deepcopy__(self, memo) -> "SupervisorState":
        # Every update copies the state three times (here and twice in Drake's abstract
        # state): a field-by-field copy costs a tenth of the generic deepcopy. The lists
        # hold lists, dicts of scalars, or arrays: one level down is all there is.
        new = copy.copy(self)
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                setattr(new, name, value.copy())
            elif isinstance(value, list):
                setattr(new, name, [_copy_entry(entry) for entry in value])
        return new


def _copy_entry(entry):
    if isinstance(entry, (list, dict, np.ndarray)):
        return entry.copy()
    return entry


def move_toward(current, goal, step: float) -> np.ndarray:
    """``current`` moved by at most ``step`` (m) toward ``goal``."""
    delta = np.asarray(goal) - current
    distance = np.linalg.norm(delta)
    return np.array(goal, float) if distance <= step else current + delta * (step / distance)


@dataclass
class _Measured:
    """What one update reads from the inputs."""

    time: float
    fuselage_state: np.ndarray
    # The tracked grasp point in H (m), its rate (m/s, in H), and whether it is fresh;
    # the tracked fixing likewise.
    p_HT: np.ndarray
    v_HT: np.ndarray
    tracking: bool
    p_HF: np.ndarray
    fixing_tracking: bool
    # The measured tcp in m (m), and the F/T interaction force (N).
    p_mE: np.ndarray
    interaction_N: float
    # The F/T force as measured, N, in m.
    ft_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # The navigation filter's health: [IMU stale, GPS stale, GPS rejected] (0/1).
    navigation_health: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def position(self) -> np.ndarray:
        return self.fuselage_state[3:6]

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self.fuselage_state[9:12]))

    @property
    def R_WH(self) -> np.ndarray:
        return rotation_WH(self.fuselage_state[0:3])


class MissionSupervisor(LeafSystem):
    """The phase machine (a discrete update every ``period_s``; float, simulation only).

    Inputs (measurements and estimates only): ``fuselage_state`` (12, the navigation
    filter's), ``p_HT`` / ``v_HT`` / ``target_valid`` (the target tracker's grasp point
    in H) and ``p_HF`` / ``v_HF`` / ``fixing_valid`` (its fixing's top), ``ee_position_m``
    (3, the tcp in m from the joint sensors), ``ft_wrench`` (6, the F/T sensor),
    ``navigation_health`` (3, the filter's [IMU stale, GPS stale, GPS rejected]; unconnected:
    healthy). Outputs: ``position_target`` (3, W), ``yaw_target`` (1),
    ``ee_target`` (12, in the arm base frame m: the impedance controller runs with
    ``target_frame: base``), ``grasp`` (1), ``vision_enabled`` (1), ``phase`` (1, index
    in PHASES). The abstract state is a ``SupervisorState`` (``supervisor.state(context)``).

    While reaching, the tcp target is the tracked grasp point plus an offset fixed in W
    that shrinks at ``reach_speed_m_s`` (so the arm keeps the tcp on the pole's world
    position while the helicopter moves); the ``ee_target`` output is recomputed from the
    tracker at every evaluation (the arm's rate), the offset at every update. The pull
    moves the tcp target up from where the gripper closed, relative to the tracked
    fixing (so the helicopter sinking under the load does not shorten the pull). The pole
    is taken as extracted when the tcp has risen relative to the fixing by
    ``insertion_depth_m + extraction_margin_m`` (measured: joints, vision) and the
    interaction force has stayed below ``release_force_N`` for ``release_time_s``.

    **Faults** (seen only in the measurements): *navigation* (the filter's health flags),
    *vision* (the target, or in the pull the fixing, not tracked where the phase needs
    it), *ft* / *joints* (a component of the F/T force / of the measured tcp unchanged,
    within STUCK_TOLERANCE, for ``stuck_periods``: frozen, dropped out or clipped at a rail). Responses, each recorded in
    ``SupervisorState.responses``: **hold** (the helicopter's target and the phase's
    progress frozen, a closing gripper reopened); **retry** (the fault cleared within
    ``fault_hold_s``: the phase resumes, its settling restarted); **abort** (held longer,
    or a navigation or F/T fault while the gripper is closed on the pole, or a timeout or
    excessive force): the gripper opens, the arm folds to its ready pose and the
    helicopter climbs ``abort_climb_m`` from where it was.

    .. pydrake_system::

        name: MissionSupervisor
        input_ports:
        - fuselage_state
        - p_HT
        - v_HT
        - target_valid
        - p_HF
        - v_HF
        - fixing_valid
        - ee_position_m
        - ft_wrench
        - navigation_health
        output_ports:
        - position_target
        - yaw_target
        - ee_target
        - grasp
        - vision_enabled
        - phase
    """

    def __init__(
        self,
        config: MissionConfig,
        *,
        hover_point_W,
        ready_tcp_H: RigidTransform,
        X_Hm: RigidTransform,
        insertion_depth_m: float,
        yaw: float = 0.0,
    ):
        super().__init__()
        self._c = config
        self._hover_point = np.asarray(hover_point_W, float)
        self._p_H_tcp = ready_tcp_H.translation()
        self._R_Hm, self._p_Hm = X_Hm.rotation().matrix(), X_Hm.translation()
        X_m_tcp = X_Hm.inverse() @ ready_tcp_H
        self._ready_m = ee_target_vector(X_m_tcp.translation(), rpy_from_rotation(X_m_tcp.rotation().matrix()))
        self._depth = insertion_depth_m
        self._yaw = yaw
        ports = dict(
            fuselage_state=FUSELAGE_STATE_SIZE,
            p_HT=3,
            v_HT=3,
            target_valid=1,
            p_HF=3,
            v_HF=3,
            fixing_valid=1,
            ee_position_m=3,
            ft_wrench=6,
            navigation_health=3,
        )
        self._in = {name: self.DeclareVectorInputPort(name, size) for name, size in ports.items()}
        initial = SupervisorState(heli_target=self.start_position())
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._update)
        # Outputs depend on the state (the reaching target also on the tracker and the
        # attitude): no algebraic loops through the controllers it commands.
        state = {self.all_state_ticket()}
        self.DeclareVectorOutputPort(
            "position_target", 3, lambda c, o: o.SetFromVector(self.state(c).heli_target), prerequisites_of_calc=state
        )
        self.DeclareVectorOutputPort(
            "yaw_target", 1, lambda c, o: o.SetFromVector([self._yaw]), prerequisites_of_calc={self.nothing_ticket()}
        )
        self.DeclareVectorOutputPort(
            "ee_target",
            EE_TARGET_SIZE,
            self._calc_ee_target,
            prerequisites_of_calc=state
            | {self._in[name].ticket() for name in ("fuselage_state", "p_HT", "v_HT", "p_HF", "v_HF")},
        )
        self.DeclareVectorOutputPort(
            "grasp", 1, lambda c, o: o.SetFromVector([self.state(c).grasp]), prerequisites_of_calc=state
        )
        self.DeclareVectorOutputPort(
            "vision_enabled", 1, lambda c, o: o.SetFromVector([self.state(c).vision]), prerequisites_of_calc=state
        )
        self.DeclareVectorOutputPort(
            "phase",
            1,
            lambda c, o: o.SetFromVector([float(PHASES.index(self.state(c).phase))]),
            prerequisites_of_calc=state,
        )

    def start_position(self) -> np.ndarray:
        """Where the flight starts (W, m)."""
        return self._hover_point + np.asarray(self._c.start_offset_m, float)

    def state(self, context) -> SupervisorState:
        """The supervisor's state in its ``context`` (``GetMyContextFromRoot`` of a root)."""
        return context.get_abstract_state(int(self._state_index)).get_value()

    # -- frames -----------------------------------------------------------------------
    def _H_to_m(self, p_H) -> np.ndarray:
        return self._R_Hm.T @ (p_H - self._p_Hm)

    def _relative_target_m(self, fuselage_state, p_H, v_H, offset_W, rate_W=np.zeros(3)) -> np.ndarray:
        """The tcp target in m at ``offset_W`` (W axes) from a tracked point fixed in W
        (``p_H``, its rate ``v_H``, in H), the offset changing at ``rate_W``; the rate is
        relative to m."""
        R_WH, u = body_rates(fuselage_state)
        offset_H = R_WH.T @ offset_W
        target = self._ready_m.copy()
        target[0:3] = self._H_to_m(p_H + offset_H)
        target[6:9] = self._R_Hm.T @ (v_H - cross3(u, offset_H) + R_WH.T @ rate_W)
        return target

    def _pull_offset_W(self, s: SupervisorState) -> np.ndarray:
        return s.pull_offset_W + s.pull_travel_m * _UP_W

    def _calc_ee_target(self, context, output):
        s = self.state(context)
        # The fuselage state only where the target moves with the base (an Eval is a few µs,
        # and this runs at every step).
        if s.phase == "grasp" and s.reach_offset_W is not None and s.grasp < 1.0:
            x = self._in["fuselage_state"].Eval(context)
            output.SetFromVector(
                self._relative_target_m(
                    x, self._in["p_HT"].Eval(context), self._in["v_HT"].Eval(context), s.reach_offset_W
                )
            )
        elif s.phase == "pull" and s.pull_offset_W is not None:
            pulling = s.pull_travel_m < self._c.pull_height_m and s.hold_fault is None
            rate = _UP_W * (self._c.pull_speed_m_s if pulling else 0.0)
            x = self._in["fuselage_state"].Eval(context)
            output.SetFromVector(
                self._relative_target_m(
                    x, self._in["p_HF"].Eval(context), self._in["v_HF"].Eval(context), self._pull_offset_W(s), rate
                )
            )
        elif s.ee_target_m is not None and s.phase not in ("abort",):
            output.SetFromVector(s.ee_target_m)
        else:
            output.SetFromVector(self._ready_m)

    # -- the phase machine ------------------------------------------------------------
    def _measure(self, context, s: SupervisorState) -> _Measured:
        # Interaction force: the F/T force change since the arm hovered free (its own weight
        # and the ready pose's statics are the baseline), N.
        force_m = self._in["ft_wrench"].Eval(context)[3:]
        if s.phase in ("navigate", "tracking_on", "approach", "hover_close"):
            s.ft_baseline = force_m.copy()
        return _Measured(
            time=context.get_time(),
            fuselage_state=self._in["fuselage_state"].Eval(context).copy(),
            p_HT=self._in["p_HT"].Eval(context).copy(),
            v_HT=self._in["v_HT"].Eval(context).copy(),
            tracking=self._in["target_valid"].Eval(context)[0] > 0.5,
            p_HF=self._in["p_HF"].Eval(context).copy(),
            fixing_tracking=self._in["fixing_valid"].Eval(context)[0] > 0.5,
            p_mE=self._in["ee_position_m"].Eval(context).copy(),
            interaction_N=float(np.linalg.norm(force_m - s.ft_baseline)),
            ft_force=force_m.copy(),
            navigation_health=(
                self._in["navigation_health"].Eval(context).copy()
                if self._in["navigation_health"].HasValue(context)
                else np.zeros(3)
            ),
        )

    def _update(self, context, state):
        s = copy.deepcopy(self.state(context))
        m = self._measure(context, s)
        if s.phase in ("grasp", "pull"):
            s.max_force = max(s.max_force, m.interaction_N)
        self._count_unchanged(s, m)
        self._check_guards(s, m)
        if not self._respond_to_faults(s, m):
            getattr(self, f"_phase_{s.phase}")(s, m)
        state.get_mutable_abstract_state(int(self._state_index)).set_value(s)

    @staticmethod
    def _go(s: SupervisorState, t: float, phase: str, reason: str | None = None, fault: str | None = None) -> None:
        if phase == "abort":
            s.responses.append(dict(t=float(t), phase=s.phase, fault=fault or "guard", response="abort", reason=reason))
            s.hold_fault = s.hold_since = None
        s.log[-1][2] = t
        s.log.append([phase, t, None])
        s.phase, s.t_phase, s.settled_since = phase, t, None
        if reason:
            s.reason = reason

    # -- faults -------------------------------------------------------------------------
    def _count_unchanged(self, s: SupervisorState, m: _Measured) -> None:
        force = m.ft_force
        # Any component unchanged: a frozen or dropped-out sensor repeats all, a saturated one
        # its clipped axis. Within STUCK_TOLERANCE: the tcp from frozen joints still moves by
        # rounding (1e-16 m); live sensor noise is 1e-4 m, 0.3 N.
        s.ft_unchanged = (
            s.ft_unchanged + 1 if s.last_ft is not None and np.any(np.abs(force - s.last_ft) <= STUCK_TOLERANCE) else 0
        )
        s.tcp_unchanged = (
            s.tcp_unchanged + 1
            if s.last_tcp is not None and np.any(np.abs(m.p_mE - s.last_tcp) <= STUCK_TOLERANCE)
            else 0
        )
        s.last_ft, s.last_tcp = force.copy(), m.p_mE.copy()

    def faults_seen(self, s: SupervisorState, m: _Measured) -> list[str]:
        """The fault classes the measurements show now (see the class docstring)."""
        seen, n = [], self._c.stuck_periods
        names = ("IMU stale", "GPS stale", "GPS rejected")
        bad = [name for name, flag in zip(names, m.navigation_health) if flag > 0.5]
        if bad:
            seen.append("navigation: " + ", ".join(bad))
        if (s.phase in ("approach", "hover_close", "grasp") and not m.tracking) or (
            s.phase == "pull" and not m.fixing_tracking
        ):
            seen.append("vision: " + ("fixing" if s.phase == "pull" else "target") + " not tracked")
        if n and s.ft_unchanged >= n:
            seen.append("ft: force measurement stuck")
        if n and s.tcp_unchanged >= n:
            seen.append("joints: tcp measurement stuck")
        return seen

    def _respond_to_faults(self, s: SupervisorState, m: _Measured) -> bool:
        """Hold, retry or abort for the faults seen; True while holding (the phase's own
        logic then waits)."""
        if s.phase in ("done", "abort"):
            return False
        seen = self.faults_seen(s, m)
        if not seen:
            if s.hold_fault is not None:
                s.responses.append(dict(t=m.time, phase=s.phase, fault=s.hold_fault, response="retry"))
                s.hold_fault = s.hold_since = None
                s.settled_since = None
            return False
        fault = seen[0]
        attached = s.phase == "pull" or (s.phase == "grasp" and s.grasp > 0.0)
        if attached and fault.split(":")[0] in ("navigation", "ft"):
            self._go(s, m.time, "abort", f"{s.phase}: {fault}", fault=fault)
            return False
        if s.hold_fault is None:
            s.hold_fault, s.hold_since = fault, m.time
            s.responses.append(dict(t=m.time, phase=s.phase, fault=fault, response="hold"))
        if s.phase == "grasp" and s.grasp < 1.0:
            s.grasp = 0.0  # not closing on a point that cannot be seen or trusted
        if m.time - s.hold_since > self._c.fault_hold_s:
            self._go(s, m.time, "abort", f"{s.phase}: {fault} for more than {self._c.fault_hold_s:g} s", fault=fault)
            return False
        s.t_phase += self._c.period_s  # a hold does not count against the phase's timeout
        return True

    def _arrived(self, m: _Measured, goal) -> bool:
        c = self._c
        return bool(np.linalg.norm(m.position - goal) < c.arrive_tolerance_m and m.speed < c.arrive_speed_m_s)

    def _check_guards(self, s: SupervisorState, m: _Measured) -> None:
        """The abort guards of every active phase: timeout, lost target, excessive force."""
        c, phase = self._c, s.phase
        if phase in ("done", "abort"):
            return
        if m.time - s.t_phase > c.phase_timeout_s:
            self._go(s, m.time, "abort", f"{phase}: timeout after {c.phase_timeout_s:.0f} s")
        elif phase in ("grasp", "pull") and m.interaction_N > c.max_interaction_force_N:
            self._go(
                s,
                m.time,
                "abort",
                f"{phase}: interaction force {m.interaction_N:.0f} N > {c.max_interaction_force_N:.0f} N",
                fault="interaction_force",
            )

    def _phase_navigate(self, s: SupervisorState, m: _Measured) -> None:
        c = self._c
        area = self._hover_point + np.asarray(c.area_offset_m)
        s.heli_target = move_toward(s.heli_target, area, c.cruise_speed_m_s * c.period_s)
        if self._arrived(m, area):
            self._go(s, m.time, "tracking_on")

    def _phase_tracking_on(self, s: SupervisorState, m: _Measured) -> None:
        s.vision = 1.0
        if m.tracking:
            s.settled_since = s.settled_since if s.settled_since is not None else m.time
            if m.time - s.settled_since > 0.5:
                self._go(s, m.time, "approach")

    def _grasp_point_seen(self, s: SupervisorState, m: _Measured) -> None:
        """``grasp_W``, where the tracked grasp point is in W by the navigation estimate:
        the mean over the approach and the close hover (the helicopter's goal)."""
        p_W = m.position + m.R_WH @ m.p_HT
        s.grasp_samples = s.grasp_samples[-100:] + [p_W]
        s.grasp_W = np.mean(s.grasp_samples, axis=0)

    def _hover_goal(self, s: SupervisorState) -> np.ndarray:
        return hover_point_W(s.grasp_W, self._p_H_tcp, self._c.standoff_m)

    def _phase_approach(self, s: SupervisorState, m: _Measured) -> None:
        c = self._c
        self._grasp_point_seen(s, m)
        goal = self._hover_goal(s)
        s.heli_target = move_toward(s.heli_target, goal, c.approach_speed_m_s * c.period_s)
        if self._arrived(m, goal):
            self._go(s, m.time, "hover_close")

    def _phase_hover_close(self, s: SupervisorState, m: _Measured) -> None:
        self._grasp_point_seen(s, m)
        s.settled_since = s.settled_since if s.settled_since is not None else m.time
        if m.time - s.settled_since > self._c.settle_time_s:
            # Reach from where the ready pose puts the tcp, relative to the grasp point.
            p_H_ready = self._p_Hm + self._R_Hm @ self._ready_m[0:3]
            s.reach_offset_W = m.R_WH @ (p_H_ready - m.p_HT)
            self._go(s, m.time, "grasp")

    def _phase_grasp(self, s: SupervisorState, m: _Measured) -> None:
        c = self._c
        s.reach_offset_W = move_toward(s.reach_offset_W, np.zeros(3), c.reach_speed_m_s * c.period_s)
        p_HE = self._p_Hm + self._R_Hm @ m.p_mE
        miss = float(np.linalg.norm(p_HE - m.p_HT))
        if miss < c.grasp_tolerance_m and not s.reach_offset_W.any():
            s.grasp = min(1.0, s.grasp + c.period_s / c.gripper_close_s)
        elif s.grasp > 0.0 and miss > 2.0 * c.grasp_tolerance_m:
            s.grasp = 0.0  # the grasp point slipped away before the fingers closed: again
            s.grasp_retries += 1
        if s.grasp >= 1.0 and m.fixing_tracking:
            s.grasped = True
            s.pull_offset_W = m.R_WH @ (p_HE - m.p_HF)
            s.ee_target_m = self._ready_m.copy()
            s.ee_target_m[0:3] = m.p_mE
            self._go(s, m.time, "pull")

    def _phase_pull(self, s: SupervisorState, m: _Measured) -> None:
        c = self._c
        s.pull_travel_m = min(c.pull_height_m, s.pull_travel_m + c.pull_speed_m_s * c.period_s)
        p_HE = self._p_Hm + self._R_Hm @ m.p_mE
        s.pull_displacement_m = float((m.R_WH @ (p_HE - m.p_HF))[2] - s.pull_offset_W[2])
        s.ee_target_m = self._relative_target_m(m.fuselage_state, m.p_HF, np.zeros(3), self._pull_offset_W(s))
        s.ee_target_m[6:9] = 0.0
        free = m.interaction_N < c.release_force_N and s.pull_displacement_m > self._depth + c.extraction_margin_m
        if free:
            s.settled_since = s.settled_since if s.settled_since is not None else m.time
            if m.time - s.settled_since >= c.release_time_s:
                s.extracted = True
                # Climb from the hover goal over the pole, not from where a gust has pushed
                # the helicopter: the pole may still be on its slide, so only straight up is reachable.
                s.retreat_goal = self._hover_goal(s) + np.array([0.0, 0.0, c.retreat_height_m])
                self._go(s, m.time, "retreat")
        else:
            s.settled_since = None

    def _phase_retreat(self, s: SupervisorState, m: _Measured) -> None:
        c = self._c
        s.heli_target = move_toward(s.heli_target, s.retreat_goal, c.approach_speed_m_s * c.period_s)
        # Carry the pole back to the ready pose, smoothly (no step in the arm's target).
        target = s.ee_target_m.copy()
        target[0:3] = move_toward(target[0:3], self._ready_m[0:3], c.reach_speed_m_s * c.period_s)
        s.ee_target_m = target
        if self._arrived(m, s.retreat_goal):
            self._go(s, m.time, "done")

    def _phase_abort(self, s: SupervisorState, m: _Measured) -> None:
        # Release, fold (the ee_target output is the ready pose in abort), climb away.
        s.grasp = 0.0
        if s.abort_hold is None:
            s.abort_hold = m.position + np.array([0.0, 0.0, self._c.abort_climb_m])
        s.heli_target = move_toward(s.heli_target, s.abort_hold, self._c.approach_speed_m_s * self._c.period_s)

    def _phase_done(self, s: SupervisorState, m: _Measured) -> None:
        pass
