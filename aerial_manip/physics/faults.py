"""Fault injection: what a mission file's ``faults:`` list may declare, and its windows.

A fault acts on one *target* (a sensor, the rotor, the pole) from ``start_s`` for
``duration_s`` (``.inf``: to the end of the run) with a ``magnitude`` whose meaning
depends on the kind (FAULT_KINDS, each with its unit). The faults act where a real fault
would: inside the sensor models (``sensors/realistic.py``), so that the estimators and
the supervisor see them only through the measurements; in the rotor (its limits scaled
down: a degraded rotor); in the pole's fixing (a jam far beyond the breakaway force).

Sensor kinds (``imu``, ``gps``, ``ft``, ``joints``, ``vision``), judged at the time the
sample is *taken* (extra latency: at the time it is output):

- ``dropout``: no samples (outputs and ``sample_time`` held); a GPS dropout is an outage.
- ``freeze``: the last output held while ``sample_time`` advances: a stuck value that
  looks fresh.
- ``bias``: a step of ``magnitude`` added to every component of the sensor's primary
  channel (imu: body rates, rad/s; gps: position, m; ft: force, N; joints: positions,
  rad; vision: both tracked points, m, in the camera frame).
- ``noise``: the noise standard deviations times ``magnitude`` (> 1): a noise burst.
- ``latency``: ``magnitude`` s more latency, rounded up to whole sample periods.
- ``ft`` only: ``saturation`` (every force component clipped to ±``magnitude`` N) and
  ``drift`` (a force bias growing at ``magnitude`` N/s from ``start_s``).
- ``vision`` only: ``occlusion`` (frames arrive, both tracking flags 0).

Other targets: ``rotor`` ``saturation`` (the rotor's thrust and hub-torque limits times
``magnitude`` in (0, 1): a degraded rotor); ``pole`` ``jam`` (the fixing's breakaway force
is ``magnitude`` N instead of the scene's, for the whole run: start_s 0, duration_s .inf).
"""

import math
from dataclasses import dataclass

from aerial_manip.core.config import check_finite, fail

SENSOR_TARGETS = ("imu", "gps", "ft", "joints", "vision")
# target -> kind -> (what the magnitude is, its unit); "" : the kind takes no magnitude.
_BIAS_UNITS = dict(imu="rad/s", gps="m", ft="N", joints="rad", vision="m")
FAULT_KINDS = {
    **{
        target: {
            "dropout": ("", ""),
            "freeze": ("", ""),
            "bias": ("step", _BIAS_UNITS[target]),
            "noise": ("noise factor > 1", "1"),
            "latency": ("extra latency", "s"),
        }
        for target in SENSOR_TARGETS
    },
    "rotor": {"saturation": ("fraction of the limits in (0, 1)", "1")},
    "pole": {"jam": ("holding force", "N")},
}
FAULT_KINDS["ft"].update(saturation=("clip level", "N"), drift=("drift rate", "N/s"))
FAULT_KINDS["vision"]["occlusion"] = ("", "")


@dataclass
class FaultConfig:
    """One injected fault (see the module docstring for the targets and kinds)."""

    # What fails: one of FAULT_KINDS ("imu", "gps", "ft", "joints", "vision", "rotor", "pole").
    target: str = "gps"
    # How: one of FAULT_KINDS[target] (e.g. "dropout").
    kind: str = "dropout"
    # When it starts, s of simulated time (>= 0), and for how long, s (> 0; .inf: to the end).
    start_s: float = 0.0
    duration_s: float = 1.0
    # Its size, in the unit of the kind (FAULT_KINDS); 0 for kinds without one.
    magnitude: float = 0.0

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def validate(self, path: str = "faults[0]") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        if self.target not in FAULT_KINDS:
            fail(f"{path}.target", f"unknown target {self.target!r}; allowed: {', '.join(FAULT_KINDS)}")
        kinds = FAULT_KINDS[self.target]
        if self.kind not in kinds:
            fail(f"{path}.kind", f"unknown kind {self.kind!r} for target {self.target}; allowed: {', '.join(kinds)}")
        check_finite(f"{path}.start_s", self.start_s)
        if self.start_s < 0.0:
            fail(f"{path}.start_s", f"must be >= 0, got {self.start_s}")
        if not (isinstance(self.duration_s, (int, float)) and self.duration_s > 0.0) or math.isnan(self.duration_s):
            fail(f"{path}.duration_s", f"must be > 0 (.inf: to the end of the run), got {self.duration_s}")
        self._validate_magnitude(f"{path}.magnitude")
        if self.target == "pole" and (self.start_s != 0.0 or math.isfinite(self.duration_s)):
            fail(
                f"{path}.duration_s",
                "a pole jam is how the fixing holds the pole for the whole run: start_s 0, duration_s .inf",
            )

    def _validate_magnitude(self, path: str) -> None:
        value, (meaning, unit) = self.magnitude, FAULT_KINDS[self.target][self.kind]
        check_finite(path, value)
        if not meaning:
            if value != 0.0:
                fail(path, f"a {self.kind} takes no magnitude (leave it 0), got {value}")
        elif self.kind in ("bias", "drift"):
            if value == 0.0:
                fail(path, f"the {meaning} of a {self.kind} must not be 0 {unit}")
        elif self.kind == "noise":
            if value <= 1.0:
                fail(path, f"must be a noise factor > 1, got {value}")
        elif self.target == "rotor":
            if not 0.0 < value < 1.0:
                fail(path, f"must be a fraction of the rotor's limits in (0, 1), got {value}")
        elif value <= 0.0:
            fail(path, f"the {meaning} must be > 0 {unit}, got {value}")

    def describe(self) -> dict:
        """The fault as the summary records it (``summary.json["faults"]``)."""
        meaning, unit = FAULT_KINDS[self.target][self.kind]
        return dict(
            target=self.target,
            kind=self.kind,
            start_s=float(self.start_s),
            end_s=float(self.end_s) if math.isfinite(self.end_s) else None,
            magnitude=float(self.magnitude),
            magnitude_meaning=meaning or None,
            unit=unit or None,
        )


@dataclass(frozen=True)
class FaultWindow:
    """A fault as the system it acts in sees it: ``kind`` over [start_s, end_s)."""

    kind: str
    start_s: float
    end_s: float
    magnitude: float

    def active(self, t: float) -> bool:
        """Whether the fault acts at time ``t`` (s): ``start_s <= t < end_s``."""
        return self.start_s <= t < self.end_s


def validate_faults(faults, path: str = "faults") -> None:
    """Validates each fault of the list, naming it ``path[i]`` in the error."""
    for i, fault in enumerate(faults):
        fault.validate(f"{path}[{i}]")


def fault_windows(faults, target: str) -> tuple[FaultWindow, ...]:
    """The windows of the faults on ``target``, in the order declared."""
    return tuple(
        FaultWindow(f.kind, float(f.start_s), float(f.end_s), float(f.magnitude)) for f in faults if f.target == target
    )
