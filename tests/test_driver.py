"""Driver model: tracks a target speed on a point-mass car; the shipped cycles are what they claim."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from components.driver import Driver
from fmu_adapter.integrators import rk4

CYCLES = Path(__file__).resolve().parents[1] / "scenarios" / "cycles"


class PointMassCar:
    """m dv/dt = pedal forces - (A + B v + C v^2): the plant the driver's feed-forward assumes."""

    def __init__(self, m=1700.0, A=130.0, B=1.5, C=0.45, F_drive=6000.0, F_brake=15000.0, lag=0.0):
        self.m, self.A, self.B, self.C, self.F_drive, self.F_brake = m, A, B, C, F_drive, F_brake
        self.lag, self.pedal = lag, 0.0  # first-order lag of the tractive force (a powertrain's response)

    def accel(self, v, accel_pedal, brake_pedal, h):
        self.pedal += (accel_pedal - self.pedal) * (h / self.lag if self.lag else 1.0)
        road = self.A + self.B * v + self.C * v * abs(v) if v > 1e-3 else 0.0
        brake = self.F_brake * brake_pedal if v > 1e-3 else 0.0
        return (self.F_drive * self.pedal - brake - road) / self.m


def drive(driver, car, target, t_end, h=0.01):
    x, v, trace = driver.initial_state(), 0.0, []
    for k in range(int(round(t_end / h))):
        t = k * h
        u = {"target_speed": target(t), "vehicle_speed": v, "target_speed_ahead": target(t + driver.t_preview)}
        y = driver.g(t, x, u)
        x = rk4(driver.f, t, x, u, h)
        v = max(0.0, v + h * car.accel(v, y["accelerator"], y["brake"], h))
        trace.append((t, target(t), v, y))
    return trace


def _ramp(t):
    return min(max(t - 2.0, 0.0), 20.0)  # 0 -> 20 m/s at 1 m/s^2 (inside 6000 N / 1700 kg), then cruise


def _errors(trace, t0, t1):
    return [abs(tv - v) for t, tv, v, _ in trace if t0 < t < t1]


def test_tracks_a_ramp_and_a_cruise_on_its_own_plant():
    """On the plant its feed-forward assumes, only the slope filter's lag remains.

    Where the slope changes, the filtered slope lags by t_filter: the error is
    bounded by a * t_filter = 0.5 m/s (measured 0.26). Elsewhere on the ramp the
    slow integral (k_i = 0.1 /s^2) holds it under 0.06 m/s (measured 0.052), and
    18 s into the cruise under 0.015 m/s (measured 0.011).
    """
    trace = drive(Driver(), PointMassCar(), _ramp, 50.0)
    assert max(_errors(trace, 0.0, 50.0)) < 0.5
    assert max(_errors(trace, 5.0, 22.0)) < 0.06
    assert max(_errors(trace, 40.0, 50.0)) < 0.015


def test_look_ahead_compensates_a_lagging_powertrain():
    """With a 0.4 s lag between pedal and force, reading the target 0.4 s ahead cuts the peak error.

    Measured: 0.51 m/s without, 0.34 m/s with the look-ahead; asserted: at least 25% less.

    The peak comes where the slope changes (start and end of the ramp): the
    filtered slope reacts after the change, the look-ahead before it.
    """
    plain = drive(Driver(), PointMassCar(lag=0.4), _ramp, 30.0)
    ahead = drive(Driver(use_look_ahead=True, t_preview=0.4), PointMassCar(lag=0.4), _ramp, 30.0)
    assert max(_errors(ahead, 0.0, 30.0)) < 0.75 * max(_errors(plain, 0.0, 30.0))


def test_holds_the_car_at_standstill_and_launches():
    target = lambda t: 0.0 if t < 3.0 else 5.0  # noqa: E731
    trace = drive(Driver(), PointMassCar(), target, 15.0)
    parked = [y for t, _, v, y in trace if t < 3.0]
    assert all(y["brake"] == pytest.approx(0.3) and y["accelerator"] == 0.0 for y in parked)
    assert trace[-1][2] == pytest.approx(5.0, abs=0.05)


def test_anti_windup_limits_overshoot_after_saturation():
    """A step the car cannot follow saturates the pedal; conditional integration keeps overshoot small."""
    target = lambda t: 30.0  # noqa: E731 - 0 -> 30 m/s at once: pedal pinned at 1 for ~10 s
    trace = drive(Driver(k_i=0.5), PointMassCar(), target, 60.0)
    assert max(v for _, _, v, _ in trace) < 30.0 * 1.03
    assert any(y["accelerator"] == 1.0 for *_, y in trace)


@pytest.mark.parametrize("name, seconds, km, kmh", [
    ("udds.csv", 1369, 11.99, 91.3), ("hwfet.csv", 765, 16.51, 96.4),
    ("us06.csv", 600, 12.89, 129.2), ("wltc_3b.csv", 1800, 23.27, 131.3)])
def test_shipped_cycles_match_their_provenance(name, seconds, km, kmh):
    with open(CYCLES / name) as fh:
        rows = [(float(r["cycSecs"]), float(r["cycMps"])) for r in csv.DictReader(fh)]
    t, v = zip(*rows)
    distance = sum(0.5 * (v[i] + v[i + 1]) * (t[i + 1] - t[i]) for i in range(len(t) - 1))
    assert t[-1] - t[0] == pytest.approx(seconds, abs=1.0)
    assert distance / 1000.0 == pytest.approx(km, abs=0.01)
    assert max(v) * 3.6 == pytest.approx(kmh, abs=0.1)
